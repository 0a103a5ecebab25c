"""The O(N) constrained Q-ILC update (``solver="banded"``, issue 18 item 3) against the dense
reference (``solver="active_set"``): the rational realisation of F, the banded KKT systems,
U_{j+1} of S-ILC and K-ILC to 1e-8, and a constrained flight replayed with the reference."""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest
import yaml

from gcs.cli import main as gcs_main
from gcs.learn import trials
from gcs.learning import (
    AccelBounds,
    KalmanILC,
    KILCParams,
    LiftedModel,
    QILCUpdater,
    QILCWeights,
    SILCParams,
    SmootherILC,
    lift_continuous,
    lift_discrete,
    second_difference,
)
from gcs.learning.banded import BandedKKT, rational_realisation

G912 = control.tf([0.08, 1.94], [1, 1.752, 2.01])  # eq. (9.12)


def _case(N: int, seed: int = 0):
    """Eight-shape eq. (9.13) on eq. (9.12) (0.25 s delay), a disturbed first trial."""
    model = lift_continuous(G912, 0.05, N, delay=0.25, n_axes=2)
    t = model.output_times()
    Yd = np.column_stack([0.5 * np.sin(np.pi * t), np.cos(0.5 * np.pi * t)])
    D = 0.05 * np.column_stack([np.sin(0.7 * t), np.cos(0.3 * t)])
    rng = np.random.default_rng(seed)
    Y = model.apply(Yd) + D + 0.002 * rng.standard_normal(Yd.shape)
    return model, Yd.copy(), Y, Yd


@pytest.mark.parametrize("delay, n_b", [(0.25, 2), (0.23, 3), (0.0, 2)])
def test_rational_realisation_reproduces_the_markov_parameters(delay, n_b):
    """A whole-sample delay leaves the 2nd-order eq. (9.12); a fractional one adds a zero."""
    h = lift_continuous(G912, 0.05, 400, delay=delay).markov[0]
    rat = rational_realisation(h)
    assert rat is not None and rat.order == 2
    assert np.count_nonzero(np.abs(rat.b) > 1e-12 * np.abs(rat.b).max()) == n_b
    assert rat.error <= 1e-11
    U = np.random.default_rng(1).standard_normal(400)
    F = LiftedModel(h[None], 0.05, 1).F_axis(0)
    np.testing.assert_allclose(rat.apply(U), F @ U, atol=1e-13 * np.abs(F @ U).max())
    np.testing.assert_allclose(rat.apply_T(U), F.T @ U, atol=1e-13 * np.abs(F.T @ U).max())


def test_no_low_order_realisation_falls_back_to_the_dense_solver():
    N = 60
    h = 1.0 / (1.0 + np.arange(N)) ** 2  # not the pulse response of a low-order system
    assert rational_realisation(h) is None
    F = LiftedModel(h[None], 0.05, 1).F_axis(0)
    upd = QILCUpdater(F, 0.05, bounds=AccelBounds(-3.0, 3.0))
    assert upd.banded is None and upd.solver == "active_set"


def test_banded_kkt_solves_the_dense_systems():
    N, k = 300, 1.0 / (3.0 * 0.05**2)
    h = lift_continuous(G912, 0.05, N, delay=0.25).markov[0]
    F = LiftedModel(h[None], 0.05, 6).F_axis(0)
    kkt = BandedKKT(rational_realisation(h), N, 1.0, 0.01, k)
    G = second_difference(N) * k
    M = F.T @ F + 0.01 * np.eye(N)
    rng = np.random.default_rng(3)
    q = rng.standard_normal(N)
    w = 10.0 ** rng.uniform(-1, 1, N - 2)  # interior-point barrier weights
    U_ref = np.linalg.solve(M + G.T @ (w[:, None] * G), q)
    np.testing.assert_allclose(kkt.newton(w)(q), U_ref, atol=1e-9 * np.abs(U_ref).max())
    w = 10.0 ** rng.uniform(-6, 6, N - 2)  # late iterations: as accurate as the dense solve
    H = M + G.T @ (w[:, None] * G)
    res_dense = np.abs(H @ np.linalg.solve(H, q) - q).max()
    assert np.abs(H @ kkt.newton(w)(q) - q).max() <= 10 * res_dense
    up = rng.random(N - 2) < 0.3
    dn = ~up & (rng.random(N - 2) < 0.3)
    A = up | dn
    b = np.where(up, 1.0, -1.0)
    K = np.block([[M, G[A].T], [G[A], np.zeros((A.sum(), A.sum()))]])
    x = np.linalg.solve(K, np.concatenate([q, b[A]]))
    U, mu = kkt.factor(None, up, dn)(q, np.concatenate([b, [0, 0]]))
    np.testing.assert_allclose(U, x[:N], atol=1e-9 * np.abs(x[:N]).max())
    np.testing.assert_allclose(mu[A], x[N:], atol=1e-9 * np.abs(x[N:]).max())
    assert np.all(mu[~A] == 0.0)


def _compare(learner_cls, params, N: int, a_max: float | None):
    model, U, Y, Yd = _case(N)
    bounds = None if a_max is None else AccelBounds(-a_max, a_max)
    ref = learner_cls(model, params, bounds, solver="active_set")
    new = learner_cls(model, params, bounds)  # the default: banded
    assert all(ax.banded is not None for ax in new.qilc.axes)
    D = Y - model.apply(U)  # the trial-invariant disturbance (and this noise)
    steps = []
    for _ in range(3):  # three iterations, the active set warm-started as in a flight
        s_ref, s_new = ref.update(U, Y, Yd), new.update(U, Y, Yd)
        steps.append((s_ref, s_new))
        U = s_ref.U_next
        Y = model.apply(U) + D
    return steps


@pytest.mark.parametrize("N, a_max", [(240, 3.0), (240, 10.0), (240, None), (600, 3.0)])
def test_silc_banded_update_equals_the_dense_reference(N, a_max):
    """S-ILC U_{j+1}, ±3 m/s² (most rows at a bound), ±10 m/s² and free, to 1e-8 m."""
    for s_ref, s_new in _compare(SmootherILC, SILCParams(), N, a_max):
        assert np.max(np.abs(s_new.U_next - s_ref.U_next)) <= 1e-8
        assert s_new.constrained == s_ref.constrained == (a_max is not None)
        if a_max is not None:
            assert all(s.startswith("banded") for s in s_new.solvers)


def test_kilc_banded_update_equals_the_dense_reference():
    """K-ILC carries its filter across trials: all three updates agree to 1e-8 m."""
    params = KILCParams(weights=QILCWeights(W_u=0.002))
    for s_ref, s_new in _compare(KalmanILC, params, 240, 3.0):
        assert np.max(np.abs(s_new.U_next - s_ref.U_next)) <= 1e-8


def test_banded_update_builds_no_dense_hessian():
    """The O(N) path never forms F^T F nor the Schur complement G M^-1 G^T (O(N^3))."""
    model, U, Y, Yd = _case(400)
    ilc = SmootherILC(model, bounds=AccelBounds(-3.0, 3.0))
    ilc.update(U, Y, Yd)
    for ax in ilc.qilc.axes:
        assert "M" not in ax.__dict__ and ax._S is None


def test_constrained_flight_replays_on_the_dense_reference(tmp_path: Path):
    """The §9.4 eight with accel_max = 3 m/s², flown in-process: every logged U_{j+1}
    (banded) is the dense reference's to 1e-8 m (e_pos per trial before and after the
    change: 81.23, 19.73, 16.66 cm)."""
    mission = yaml.safe_load(Path("missions/eight_antx_silc.yaml").read_text())
    mission["learning"]["constraints"] = {"accel_max": 3.0}
    path = tmp_path / "eight_accel.yaml"
    path.write_text(yaml.safe_dump(mission))
    assert gcs_main(["fly", str(path), "--inprocess", "--out", str(tmp_path / "run")]) == 0
    recs = trials(tmp_path / "run" / "run.mcap")
    assert len(recs) == 3
    r0 = recs[0]
    model = LiftedModel(r0.markov, r0.t_ilc, r0.shift, r0.delay_steps)
    p = r0.params
    ref = SmootherILC(model, SILCParams(P0=p["P0"], R=p["R"], Q=p["Q"], weights=QILCWeights(
        p["W_e"], p["W_du"], p["W_u"])), AccelBounds(-3.0, 3.0), solver="active_set")
    n_active = 0
    for r in recs[:-1]:
        s = ref.update(r.U_j, r.Y_j, r.Y_d)
        n_active += s.constrained
        assert np.max(np.abs(np.asarray(r.U_next) - s.U_next)) <= 1e-8
    assert n_active >= 1  # the bound was active: the constrained path was flown


def test_identified_fourth_order_model_is_realised_and_solved_alike():
    """An identified-style discrete model (4 states, 3-sample input delay, lift_discrete):
    realised at order 4, constrained U_{j+1} equal to the dense reference to 1e-8 m."""
    rng = np.random.default_rng(5)
    poles = [0.9 + 0.1j, 0.9 - 0.1j, 0.7, 0.5]
    A = np.zeros((4, 4))  # companion form
    A[0] = -np.real(np.poly(poles))[1:]
    A[1:, :3] = np.eye(3)
    B = np.array([[1.0], [0], [0], [0]])
    C = rng.uniform(0.02, 0.05, (1, 4))
    model = lift_discrete(A, B, C, [[0.0]], 0.05, 300, delay_steps=3, n_axes=2)
    rat = rational_realisation(model.markov[0])
    assert rat is not None and rat.order == 4
    t = model.output_times()
    Yd = np.column_stack([0.5 * np.sin(np.pi * t), np.cos(0.5 * np.pi * t)])
    Y = model.apply(Yd) + 0.05 * np.column_stack([np.sin(0.7 * t), np.cos(0.3 * t)])
    bounds = AccelBounds(-3.0, 3.0)
    ref = SmootherILC(model, bounds=bounds, solver="active_set").update(Yd, Y, Yd)
    new = SmootherILC(model, bounds=bounds).update(Yd, Y, Yd)
    assert new.constrained and all(s.startswith("banded") for s in new.solvers)
    assert np.max(np.abs(new.U_next - ref.U_next)) <= 1e-8
