"""S-ILC and K-ILC objects: shapes, equivalences, convergence, and a reduced Table 9.2 run."""

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from gcs.learning import (
    AccelBounds,
    KalmanILC,
    KILCParams,
    SmootherILC,
    e_pos,
    lift_continuous,
    relative_indicators,
    rts_random_walk,
)

G912 = control.tf([0.08, 1.94], [1, 1.752, 2.01])


@pytest.fixture(scope="module")
def model():
    return lift_continuous(G912, 0.05, 80, delay=0.25)


def _signals(model, n_axes=1):
    t = model.output_times()
    Yd = np.column_stack([0.5 * np.sin(np.pi * t), np.cos(0.5 * np.pi * t)])[:, :n_axes]
    D = 0.1 * np.column_stack([np.sin(t), np.cos(t)])[:, :n_axes]
    return Yd.squeeze(), D.squeeze()


def test_kilc_full_covariance_equals_scalar_form(model):
    rng = np.random.default_rng(8)
    Yd, D = _signals(model)
    full, auto = KalmanILC(model, covariance="full"), KalmanILC(model)
    Ua = Uf = Yd.copy()
    for _ in range(4):
        noise = 0.01 * rng.standard_normal(model.n_samples)
        sf = full.update(Uf, model.apply(Uf) + D + noise, Yd)
        sa = auto.update(Ua, model.apply(Ua) + D + noise, Yd)
        assert_allclose(sf.U_next, sa.U_next, rtol=1e-10, atol=1e-12)
        Uf, Ua = sf.U_next, sa.U_next
    assert_allclose(full.P[0], auto.P[0] * np.eye(model.n_samples), atol=1e-14)


def test_kilc_first_gain_is_0_91(model):
    # Table 9.1: P(0) = 0.1, R = 0.01 -> K = 0.1 / 0.11 on the first trial
    Yd, _ = _signals(model)
    k = KalmanILC(model, KILCParams())
    step = k.update(Yd, model.apply(Yd) + 1.0, Yd)
    assert_allclose(step.D_hat, 0.1 / 0.11, rtol=1e-12)


def test_silc_estimate_is_the_smoothed_residual(model):
    rng = np.random.default_rng(9)
    Yd, D = _signals(model)
    Y = model.apply(Yd) + D + 0.01 * rng.standard_normal(model.n_samples)
    ilc = SmootherILC(model)
    ref = rts_random_walk(Y - model.apply(Yd), 0.1, 0.1, 0.01).d_hat
    assert_allclose(ilc.estimate(Yd, Y), ref, atol=1e-12)


def test_two_axes_equal_two_single_axes(model):
    Yd2, D2 = _signals(model, 2)
    m2 = model.with_axes(2)
    U = Yd2.copy()
    Y = m2.apply(U) + D2
    s2 = SmootherILC(m2).update(U, Y, Yd2)
    for a in range(2):
        s1 = SmootherILC(model).update(U[:, a], Y[:, a], Yd2[:, a])
        assert_allclose(s2.U_next[:, a], s1.U_next, atol=1e-12)
    assert s2.U_next.shape == (model.n_samples, 2)


@pytest.mark.parametrize("cls", [SmootherILC, KalmanILC])
def test_exact_model_error_decreases_monotonically(model, cls):
    # noise-free, exact model: the norm-optimal update is monotone (W_du slows, not stops it)
    Yd, D = _signals(model)
    ilc = cls(model)
    U = Yd.copy()
    errs = []
    for _ in range(12):
        Y = model.apply(U) + D
        errs.append(np.linalg.norm(Yd - Y))
        U = ilc.update(U, Y, Yd).U_next
    assert errs[-1] < 0.15 * errs[0]
    assert all(b <= a * 1.0001 for a, b in zip(errs, errs[1:], strict=False))


def test_constrained_update_respects_acceleration_bound(model):
    Yd, D = _signals(model, 2)
    m2 = model.with_axes(2)
    ilc = SmootherILC(m2, bounds=AccelBounds(-3.0, 3.0))
    step = ilc.update(Yd, m2.apply(Yd) + D, Yd)
    assert step.constrained
    acc = np.diff(step.U_next, 2, axis=0) / 0.05**2
    assert np.all(np.abs(acc) <= 3.0 * (1 + 1e-6))


def test_epos_and_indicators_reproduce_table_9_4_arithmetic():
    P = np.zeros((4, 2))
    Pd = np.column_stack([np.full(4, 0.3), np.full(4, 0.4)])
    assert e_pos(P, Pd) == pytest.approx(0.5)
    ind = relative_indicators([0.422, 0.040, 0.018])
    assert_allclose(ind["rel_to_first"][1:], [9.48, 4.27], atol=0.01)  # thesis: 9.59, 4.29
    assert_allclose(ind["rel_change"][1:], [90.52, 55.0], atol=0.01)  # (rounded inputs)


def test_reduced_table_9_2_run():
    from studies.table_9_2 import StudyConfig, run_study

    s = run_study(StudyConfig(), 5, plants=3, repeats=1, seed=1, workers=1)
    # noise floor sigma sqrt(N) = 0.01 * 20 = 0.2 plus the learning's own noise
    for a in ("S-ILC", "K-ILC"):
        assert 0.2 < s[a]["steady"][0] < 0.3
        assert s[a]["first"][0] < 0.2 * s[a]["E0"]
