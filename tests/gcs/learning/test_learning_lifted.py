"""Lifted models against simulated (scipy lsim, zero-order hold) impulse and input responses."""

import control
import numpy as np
import pytest
import scipy.signal as sig
from numpy.testing import assert_allclose

from gcs.learning.lifted import LiftedModel, lift_continuous, lift_discrete

# eq. (9.12): ANT-X closed loop x_sp -> x
G912 = control.tf([0.08, 1.94], [1, 1.752, 2.01])


def _simulate(num, den, t_ilc, delay, u, n_out, fine=10):
    """Zero-order-hold input ``u`` delayed by ``delay``, simulated on a grid t_ilc/fine."""
    dt = t_ilc / fine
    n_fine = (n_out + 1) * fine
    t = dt * np.arange(n_fine)
    shift = round(delay / dt)
    assert abs(shift * dt - delay) < 1e-12, "delay must be on the fine grid"
    u_fine = np.zeros(n_fine)
    u_fine[shift:shift + len(u) * fine] = np.repeat(u, fine)[: n_fine - shift]
    _, y, _ = sig.lsim((num, den), u_fine, t, interp=False)  # interp=False: zero-order hold
    return y[::fine][:n_out]  # y(k t_ilc), k = 0..n_out-1


@pytest.mark.parametrize("delay", [0.0, 0.25, 0.27])
def test_markov_parameters_match_simulated_pulse_response(delay):
    t_ilc, N = 0.05, 60
    model = lift_continuous(G912, t_ilc, N, delay=delay)
    # relative degree: one sample of hold + the whole samples of dead time
    assert model.shift == {0.0: 1, 0.25: 6, 0.27: 6}[delay]
    y = _simulate([0.08, 1.94], [1, 1.752, 2.01], t_ilc, delay, np.array([1.0]),
                  model.shift + N)
    assert_allclose(y[: model.shift], 0.0, atol=1e-12)  # nothing before y(m)
    # lsim's ZOH discretisation on the fine grid is exact: rounding-level agreement
    assert_allclose(model.markov[0], y[model.shift:], rtol=0, atol=1e-10)


def test_eq_9_12_at_t_ilc_005_has_shift_six():
    model = lift_continuous(G912, 0.05, 200, delay=0.25)
    assert (model.shift, model.delay_steps) == (6, 5)
    assert_allclose(model.output_times()[0], 0.30)


def test_F_times_U_equals_simulated_trial():
    rng = np.random.default_rng(1)
    t_ilc, N, delay = 0.05, 80, 0.25
    model = lift_continuous(G912, t_ilc, N, delay=delay)
    U = rng.standard_normal(N)
    y = _simulate([0.08, 1.94], [1, 1.752, 2.01], t_ilc, delay, U, model.shift + N)
    assert_allclose(model.apply(U), y[model.shift:], atol=1e-10)
    F = model.F
    assert np.allclose(F, np.tril(F)) and np.all(np.diag(F) != 0)


def test_lift_discrete_matches_dlsim_with_delay():
    sysd = control.sample_system(control.ss(G912), 0.05, method="zoh")
    A, B, C, D = (np.asarray(M) for M in (sysd.A, sysd.B, sysd.C, sysd.D))
    N, d = 50, 5
    model = lift_discrete(A, B, C, D, 0.05, N, delay_steps=d)
    assert model.shift == d + 1
    u = np.zeros(N + d + 1)
    u[0] = 1.0
    _, y, _ = sig.dlsim((A, B, C, D, 0.05), np.concatenate([np.zeros(d), u])[: N + d + 1])
    assert_allclose(model.markov[0], y[d + 1:, 0], atol=1e-14)
    # and agrees with the continuous lifting with the same (whole-sample) delay
    cont = lift_continuous(G912, 0.05, N, delay=0.25)
    assert_allclose(model.markov, cont.markov, atol=1e-12)


def test_two_axes_block_model_and_shapes():
    one = lift_continuous(G912, 0.05, 30, delay=0.25)
    two = one.with_axes(2)
    assert two.F.shape == (60, 60)
    assert_allclose(two.F[:30, 30:], 0.0)
    U = np.random.default_rng(2).standard_normal((30, 2))
    Y = two.apply(U)
    assert_allclose(Y[:, 1], one.apply(U[:, 1]))
    with pytest.raises(ValueError, match=r"expected \(30, 2\)"):
        two.apply(U[:, 0])


def test_model_is_a_value():
    h = np.array([[1.0, 0.5, 0.25]])
    m = LiftedModel(h, 0.1, 1)
    h[0, 0] = 7.0
    assert m.markov[0, 0] == 1.0
    with pytest.raises(ValueError):
        m.markov[0, 0] = 3.0
    with pytest.raises(ValueError, match=r"diagonal of F\) is zero"):
        LiftedModel(np.array([[0.0, 1.0]]), 0.1, 0)
