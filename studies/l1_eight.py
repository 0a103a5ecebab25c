"""L1-augmented PX4 position loop on the eight-shape (thesis §10.4.1, eq. 9.13), in SITL.

Usage::

    python -m studies.l1_eight                 # nominal / perturbed x stock / L1
    python -m studies.l1_eight --laps 2 --mass-scale 1.3 --drag-scale 2 --no-figures
    python -m studies.l1_eight --no-figures --spread 0 1 2 3 4 5   # + mean +- std over seeds

The antx (base profile: m = 0.27 kg, c_D = 0.1) flies the eight-shape of eq. (9.13)
(``x_d = sin(pi t)/2``, ``y_d = cos(pi t/2)``, ``z_d = -2``) for ``--laps`` periods of
4 s from a hover at its start point. The FCC stream (100 Hz, through the modelled 0.11 s
set-point link) sends PX4 trajectory set-points: position, velocity and acceleration
feed-forward of the reference, sent one link delay ahead; *stock* sends these as they are,
*L1* adds the adaptive acceleration of :class:`fcc.adaptive.l1.L1Augmentation`. The
*perturbed* vehicle has ``--mass-scale`` x mass and ``--drag-scale`` x body drag, which
neither PX4 (MPC_THR_HOVER is unchanged) nor the L1 reference model knows. Prints e_pos
(eq. 9.11, mean horizontal error to the reference) for the four runs and the ratios.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fcc.adaptive.cascade import VehicleState
from fcc.adaptive.l1 import L1Augmentation, L1Design
from learnfly.metrics import e_pos
from learnfly.parallel import run_map
from learnfly.trajectory import eight_913

PERIOD = 4.0  # s, period of eq. (9.13) (y component)


def eight(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (9.13) at ``t - t_i = t``: NED position, velocity, acceleration."""
    p, v, a = eight_913(np.array([t]))
    return p[0], v[0], a[0]


@dataclass(frozen=True)
class EightCase:
    name: str
    l1: bool
    mass_scale: float = 1.0
    drag_scale: float = 1.0
    laps: int = 3
    seed: int = 1
    design: L1Design | None = None
    lead: float = 0.0  # s, extra feed-forward lead for the attitude-loop lag


@dataclass(frozen=True)
class EightResult:
    case: EightCase
    t: np.ndarray
    p: np.ndarray  # (N, 2) truth NE
    p_d: np.ndarray
    sigma_hat: np.ndarray
    u_ad: np.ndarray
    fallback: str

    @property
    def e_pos(self) -> float:
        return e_pos(self.p, self.p_d)


def fly_eight(case: EightCase) -> EightResult:
    from fcu_sim.control.position import TrajectorySetpoint
    from fcu_sim.harness import Simulation
    from learnfly.px4 import NavState

    sim = Simulation.create("antx", seed=case.seed)
    bp = sim.body.params
    sim.body.params = replace(bp, mass=bp.mass * case.mass_scale,
                              c_drag=bp.c_drag * case.drag_scale)  # unknown to everyone
    sim.arm()
    sim.takeoff(2.0)
    sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    sim.start_offboard()
    start = eight(0.0)[0]
    sim.stream_position(lambda t: start, 20.0, 0.0)
    sim.run(6.0)
    sim.remove_task("offboard")
    design = case.design or L1Design.from_params(sim.params, delay=sim.setpoint_delay)
    l1 = L1Augmentation(design, enabled=case.l1)
    t_i = sim.t
    log: dict[str, list] = {k: [] for k in ("t", "p", "pd", "s", "u")}
    horizon = case.laps * PERIOD

    def task(s, t: float) -> None:
        tau = t - t_i
        est = s.estimate
        vs = VehicleState(t, est.position.copy(), est.velocity.copy(), s.truth.quaternion,
                          bool(est.position_valid and est.velocity_valid))
        # the reference one link delay (+ the attitude lag) ahead, then hold the end point
        ahead = tau + design.delay + case.lead
        p_d, v_d, a_d = eight(ahead) if ahead < horizon else (
            eight(horizon)[0], np.zeros(3), np.zeros(3))
        cmd = l1.update(t, vs, p_d, v_d, a_d)
        if cmd.ok:
            s.send(TrajectorySetpoint(cmd.position, cmd.velocity, cmd.acceleration, 0.0))
        else:
            s.send_position(p_d, 0.0)  # fallback: PX4 position hold on the reference
        if tau <= horizon:
            log["t"].append(tau)
            log["p"].append(s.truth.position[:2])
            log["pd"].append(eight(tau)[0][:2])
            log["s"].append(l1.sigma_hat.copy())
            log["u"].append(l1.u_ad.copy())

    sim.add_task(0.01, task, "fcc-l1")
    sim.run(horizon + 0.01)
    arr = {k: np.asarray(v, dtype=float) for k, v in log.items()}
    return EightResult(case, arr["t"], arr["p"], arr["pd"], arr["s"], arr["u"], l1.reason)


def save_figure(out: Path, results: list[EightResult]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
    ax[0].plot(results[0].p_d[:, 1], results[0].p_d[:, 0], "k--", label="reference (9.13)")
    for r in results:
        ax[0].plot(r.p[:, 1], r.p[:, 0], label=f"{r.case.name} ({r.e_pos:.3f} m)")
        if r.case.l1:
            ax[1].plot(r.t, r.sigma_hat[:, 0], label=f"{r.case.name} sigma_hat N")
            ax[1].plot(r.t, r.sigma_hat[:, 1], label=f"{r.case.name} sigma_hat E")
    ax[0].set_xlabel("East [m]")
    ax[0].set_ylabel("North [m]")
    ax[0].axis("equal")
    ax[0].legend(fontsize=7)
    ax[0].grid(True)
    ax[1].set_xlabel("t - t_i [s]")
    ax[1].set_ylabel("sigma_hat [m/s^2]")
    ax[1].legend(fontsize=7)
    ax[1].grid(True)
    fig.tight_layout()
    path = out / "l1_eight.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--laps", type=int, default=3, help="eight-shape periods of 4 s (3)")
    p.add_argument("--mass-scale", type=float, default=1.3, help="perturbed mass factor (1.3)")
    p.add_argument("--drag-scale", type=float, default=2.0, help="perturbed drag factor (2)")
    p.add_argument("--seed", type=int, default=1, help="simulation seed (1)")
    p.add_argument("--spread", type=int, nargs="+", default=None, metavar="SEED",
                   help="also fly these seeds and print mean +- std (e.g. 0 1 2 3 4 5)")
    p.add_argument("--workers", type=int, default=2, help="parallel runs (2)")
    p.add_argument("--out", type=Path, default=Path("runs/studies/l1_eight"),
                   help="directory for the PNG figure (runs/studies/l1_eight)")
    p.add_argument("--no-figures", action="store_true", help="skip the figure")
    a = p.parse_args(argv)
    ms, ds = a.mass_scale, a.drag_scale
    cases = [EightCase("stock nominal", False, laps=a.laps, seed=a.seed),
             EightCase("stock perturbed", False, ms, ds, a.laps, a.seed),
             EightCase("L1 nominal", True, laps=a.laps, seed=a.seed),
             EightCase("L1 perturbed", True, ms, ds, a.laps, a.seed)]
    res = run_map(fly_eight, cases, workers=a.workers)
    print(f"Eight-shape (eq. 9.13), {a.laps} laps; perturbed = {ms:g} x mass, {ds:g} x drag "
          "(unknown to the controllers); e_pos of eq. (9.11)")
    print(f"{'case':<18}{'e_pos [m]':>11}  fallback")
    for r in res:
        print(f"{r.case.name:<18}{r.e_pos:>11.4f}  {r.fallback or '-'}")
    sn, sp, ln, lp = (r.e_pos for r in res)
    print(f"stock: perturbed / nominal = {sp / sn:.3f}")
    print(f"L1:    perturbed / nominal = {lp / ln:.3f}  (target <= 1.20)")
    print(f"L1 perturbed / stock nominal = {lp / sn:.3f}")
    ok = lp <= 1.2 * ln and sp / sn > lp / ln
    print(f"acceptance (L1 within 20 % of nominal, stock degrades more): {'yes' if ok else 'NO'}")
    if not a.no_figures:
        print(f"  wrote {save_figure(a.out, res)}")
    if a.spread:
        print(spread(a.spread, cases, a.workers))
    return 0


def spread(seeds: list[int], cases: list[EightCase], workers: int) -> str:
    """The four cases over ``seeds``: e_pos and the ratios, mean +- std."""
    runs = [replace(c, seed=s) for s in seeds for c in cases]
    e = np.array([r.e_pos for r in run_map(fly_eight, runs, workers=workers)]).reshape(
        len(seeds), len(cases))
    out = [f"over seeds {seeds}: e_pos [m] mean +- std"]
    for k, c in enumerate(cases):
        out.append(f"  {c.name:<18}{e[:, k].mean():.4f} +- {e[:, k].std(ddof=1):.4f}")
    for name, i in (("stock", 0), ("L1", 2)):
        r = e[:, i + 1] / e[:, i]
        out.append(f"  {name} perturbed / nominal = {r.mean():.3f} +- {r.std(ddof=1):.3f}")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
