"""Table 9.4 over seeds: S-ILC vs K-ILC on the eight-shape in flight (thesis §9.4), in-process.

Usage::

    python -m studies.table_9_4_seeds                       # seeds 0-9, 4 trials, stock PX4
    python -m studies.table_9_4_seeds --seeds 0 1 2 --trials 3 --controller l1 --json out.json

Each seed flies ``missions/eight_antx_silc.yaml`` (Table 9.1's parameters, t_ILC = 0.05 s,
the model of eq. 9.12) once with S-ILC and once with K-ILC in the in-process arena
(:class:`gcs.inprocess.InProcessArena`, sim time) with the same seed, so the two runs of a
seed share the sensor-noise and mocap draws up to the point where their set-points differ:
the per-seed difference K - S is a paired comparison. Prints e_pos (eq. 9.11) per trial as
mean +- std over the seeds, the paired difference, and the evidence for why the two are
close: the estimators' gains with Table 9.1's parameters
(:func:`estimator_gains`) and the trial-to-trial noise floor (std of e_pos over the seeds
at j = 0, where both algorithms fly the same U_0 = Y_d).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from learnfly.parallel import run_map
from studies.output import write_json

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "eight_antx_silc.yaml"
THESIS = {"s-ilc": [0.422, 0.040, 0.018], "k-ilc": [0.422, 0.072, 0.050, 0.044]}  # Table 9.4


@dataclass(frozen=True)
class Case:
    seed: int
    algorithm: str  # s-ilc | k-ilc
    trials: int = 4
    controller: str = "px4"


def fly(case: Case) -> list[float]:
    """e_pos [m] per trial of one in-process mission flight."""
    from gcs.inprocess import InProcessArena
    from gcs.links import InProcessLink
    from gcs.mission import load_mission
    from gcs.runner import MissionRunner

    m = load_mission(MISSION)
    m = replace(m, controller=case.controller,
                learning=replace(m.learning, algorithm=case.algorithm, iterations=case.trials))
    world = InProcessArena(m.vehicle, m.arena, seed=case.seed)
    world.run(1.0)
    res = MissionRunner(m, InProcessLink(world), progress=lambda s: None).run()
    if world.fcc.controller.name != case.controller:
        raise RuntimeError(f"seed {case.seed} {case.algorithm}: the FCC fell back to "
                           f"{world.fcc.controller.name}")
    return [float(e) for e in res.e_pos]


def estimator_gains(P0: float = 0.1, R: float = 0.01, Q: float = 0.1, N: int = 121,
                    trials: int = 4) -> dict[str, object]:
    """How much of the trial residual r = Y_j - F U_j each estimator puts into D_hat.

    K-ILC (Schoellig et al.): D_hat_j = D_hat_{j-1} + K_j (r_j - D_hat_{j-1}) with the scalar
    gain K_j = P_j / (P_j + R), P_{j+1} = (1 - K_j) P_j + Q. S-ILC (Algorithm 3): D_hat = S r
    with the RTS smoother S of eqs. (9.3)-(9.4). Returned: K_j for the first trials, and for
    S its DC gain (mean row sum: the share of a slowly varying disturbance it removes) and
    its white-noise gain trace(S S^T)/N (the share of measurement-noise variance fed into
    U_{j+1}; K-ILC's is K_j^2 on the innovation)."""
    from gcs.learning.smoother import smoother_operator

    K, P = [], P0
    for _ in range(trials):
        k = P / (P + R)
        K.append(k)
        P = (1.0 - k) * P + Q
    S, _ = smoother_operator(N, P0, Q, R)
    return {"kilc_gain": K, "silc_dc_gain": float(S.sum(axis=1).mean()),
            "silc_noise_gain": float(np.trace(S @ S.T) / N),
            "kilc_noise_gain": [k * k for k in K]}


def summarise(res: dict[str, np.ndarray]) -> dict[str, object]:
    """Mean/std per trial for both algorithms and the paired difference K - S."""
    S, K = res["s-ilc"], res["k-ilc"]
    n = min(S.shape[1], K.shape[1])
    d = K[:, :n] - S[:, :n]
    return {
        "seeds": int(S.shape[0]),
        "s-ilc": {"mean": S.mean(0).tolist(), "std": S.std(0, ddof=1).tolist()},
        "k-ilc": {"mean": K.mean(0).tolist(), "std": K.std(0, ddof=1).tolist()},
        "paired_k_minus_s": {"mean": d.mean(0).tolist(), "std": d.std(0, ddof=1).tolist(),
                             "s_better_share": (d > 0).mean(0).tolist(),
                             "relative_mean": (d / K[:, :n]).mean(0).tolist()},
        "noise_floor_j0_std": float(np.concatenate([S[:, 0], K[:, 0]]).std(ddof=1)),
        "per_seed": {"s-ilc": S.tolist(), "k-ilc": K.tolist()},
    }


def table(summary: dict, gains: dict, controller: str) -> str:
    cm = 100.0
    out = [f"Table 9.4 over {summary['seeds']} seeds (in-process, controller {controller}); "
           "e_pos [cm], mean +- std",
           f"{'j':>2}  {'S-ILC':>13}  {'K-ILC':>13}  {'K - S (paired)':>15}  {'S better':>8}"
           f"  {'(K-S)/K':>7}  {'thesis S / K':>13}"]
    s, k, p = summary["s-ilc"], summary["k-ilc"], summary["paired_k_minus_s"]
    for j in range(len(p["mean"])):
        ts = THESIS["s-ilc"][j] * cm if j < len(THESIS["s-ilc"]) else float("nan")
        tk = THESIS["k-ilc"][j] * cm if j < len(THESIS["k-ilc"]) else float("nan")
        out.append(f"{j:>2}  {s['mean'][j] * cm:6.2f} +- {s['std'][j] * cm:4.2f}"
                   f"  {k['mean'][j] * cm:6.2f} +- {k['std'][j] * cm:4.2f}"
                   f"  {p['mean'][j] * cm:+6.2f} +- {p['std'][j] * cm:4.2f}"
                   f"  {100 * p['s_better_share'][j]:7.0f}%  {100 * p['relative_mean'][j]:+6.1f}%"
                   f"  {ts:5.1f} / {tk:5.1f}")
    out.append(f"noise floor: std of e_pos at j = 0 (same U_0 for all) = "
               f"{summary['noise_floor_j0_std'] * cm:.2f} cm")
    out.append("estimators with Table 9.1 (P0 = 0.1, R = 0.01, Q = 0.1): K-ILC gain K_j = "
               + ", ".join(f"{g:.3f}" for g in gains["kilc_gain"])
               + f"; S-ILC smoother DC gain {gains['silc_dc_gain']:.3f}, white-noise gain "
               f"{gains['silc_noise_gain']:.3f} (K-ILC: {gains['kilc_noise_gain'][0]:.3f})")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=list(range(10)),
                   help="arena seeds (0-9)")
    p.add_argument("--trials", type=int, default=4, help="trials j = 0.. per flight (4)")
    p.add_argument("--controller", default="px4", choices=("px4", "l1"),
                   help="the FCC's position controller (px4)")
    p.add_argument("--workers", type=int, default=1, help="parallel flights (1)")
    p.add_argument("--json", type=Path, default=None, help="also write the summary here")
    a = p.parse_args(argv)
    cases = [Case(s, alg, a.trials, a.controller) for s in a.seeds for alg in ("s-ilc", "k-ilc")]
    flights = run_map(fly, cases, workers=a.workers)
    res = {alg: np.array([e for c, e in zip(cases, flights, strict=True) if c.algorithm == alg])
           for alg in ("s-ilc", "k-ilc")}
    summary = summarise(res)
    from gcs.mission import load_mission

    m = load_mission(MISSION)
    lp = m.learning
    gains = estimator_gains(lp.P0, lp.R, lp.Q, int(round(m.trajectory.duration / lp.t_ilc)) + 1,
                            a.trials)
    summary["estimators"] = gains
    summary["controller"] = a.controller
    print(table(summary, gains, a.controller))
    write_json(a.json, summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
