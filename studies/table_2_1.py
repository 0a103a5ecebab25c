"""Reproduce thesis Table 2.1 (hedging vs standard MRAC position control, §2.4) in SITL.

Usage::

    python -m studies.table_2_1                       # documented stair + step sweep
    python -m studies.table_2_1 --steps 0.05 --no-figures

The antx ``ch2`` profile (m = 0.25 kg, c_D = 0.1, M_phi = 9, M_theta = 5.5 rad/s) flies
in-process; the Ch. 2 cascade (:class:`fcc.adaptive.cascade.AdaptivePositionController`)
runs as a 250 Hz task and sends attitude + thrust set-points in OFFBOARD (set-point link
delay 0). A stair in x and y (psi_d = 0, both axes together) with levels
``a * [0, 1, 2, 1, 0, -1, -2, -1, 0]`` held 5 s each, starting 1 s after engagement;
``a = 0.05 m`` is the documented stair (the thesis does not give one, see
``docs/adaptive.md``). Prints peak and RMS of e^P (eq. 2.25) for hedging (gamma_H = 300)
and standard MRAC (gamma_M = 100) next to the thesis, then standard MRAC at gamma = 300,
and writes Figs. 2.3-2.6-style PNGs for the documented stair.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fcc.adaptive.cascade import AdaptivePositionController, CascadeDesign, VehicleState
from fcc.adaptive.mrac import MracDesign
from learnfly.parallel import run_map

#: Table 2.1: (peak, RMS) of e^P [m].
THESIS_2_1 = {"hedging": (0.0805, 0.0136), "standard": (0.1110, 0.0314)}
LEVELS = (0, 1, 2, 1, 0, -1, -2, -1, 0)
DOCUMENTED_STEP = 0.05
HOLD = 5.0
T_START = 1.0


def stair(t: float, step: float, hold: float = HOLD, t_start: float = T_START) -> float:
    """Stair command [m] at time ``t`` after engagement (0 before ``t_start``)."""
    if t < t_start:
        return 0.0
    k = min(int((t - t_start) // hold) + 1, len(LEVELS) - 1)
    return step * LEVELS[k]


def stair_duration(hold: float = HOLD, t_start: float = T_START) -> float:
    return t_start + hold * (len(LEVELS) - 1) + hold


@dataclass(frozen=True)
class Case:
    """One SITL run: vehicle, MRAC design, stair step, axes that follow the stair."""

    name: str
    vehicle: str
    profile: str | None
    mrac: MracDesign
    step: float
    axes: tuple[str, ...] = ("x", "y")
    seed: int = 1
    noise: bool = True
    hold: float = HOLD
    dt: float = 0.004
    thesis: str | None = None  # key into the thesis table this run is compared with


@dataclass(frozen=True)
class StairResult:
    case: Case
    t: np.ndarray  # s after engagement
    p: np.ndarray  # (N, 2) NE position relative to the engagement point
    p_i: np.ndarray  # ideal reference (eq. 2.18)
    p_r: np.ndarray  # modified reference (eq. 2.19)
    c: np.ndarray
    u: np.ndarray  # (N, 2) [theta_p, phi_p]
    w: np.ndarray  # achieved [theta, phi]
    W: np.ndarray  # (N, 4) W_x_hat x (11, 21), y (11, 21)
    fallback: str

    @property
    def e(self) -> np.ndarray:
        """e^P of eq. (2.25) (e^x of eq. 2.28 on a one-axis run)."""
        d = self.p - self.p_i
        cols = [0] if self.case.axes == ("x",) else [0, 1]
        return np.sqrt(np.sum(d[:, cols] ** 2, axis=1))

    @property
    def peak(self) -> float:
        return float(np.max(self.e)) if self.e.size else math.nan

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(self.e**2))) if self.e.size else math.nan


def run_stair(case: Case) -> StairResult:
    """Take off (or arm the rig), engage the Ch. 2 cascade in OFFBOARD, fly the stair."""
    from fcu_sim.harness import Simulation
    from learnfly.px4 import NavState

    sim = Simulation.create(case.vehicle, case.profile, seed=case.seed, noise=case.noise,
                            setpoint_delay=0.0)
    rig = bool(sim.vehicle.body.rig)
    if rig:
        sim.arm(force=True)
        sim.run(1.0)
    else:
        sim.arm()
        sim.takeoff(2.0)
        sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
        sim.run(3.0)
    design = CascadeDesign(mrac=case.mrac, axes=case.axes, mass=sim.vehicle.body.mass,
                           hover_thrust=float(sim.params.get("MPC_THR_HOVER")),
                           e_ref_max=5.0)
    ctrl = AdaptivePositionController(design)
    log: dict[str, list] = {k: [] for k in ("t", "p", "pi", "pr", "c", "u", "w", "W")}
    state = {"t0": None, "hold": sim.estimate.position.copy(), "yaw": 0.0}

    def vehicle_state(s) -> VehicleState:
        est = s.estimate
        return VehicleState(s.t, est.position.copy(), est.velocity.copy(),
                            s.truth.quaternion, bool(est.position_valid
                                                     and est.velocity_valid))

    def task(s, t: float) -> None:
        vs = vehicle_state(s)
        if state["t0"] is None:  # stream a hold set-point until OFFBOARD is engaged
            s.send_attitude(np.array([1.0, 0.0, 0.0, 0.0]), design.hover_thrust)
            return
        tr = t - state["t0"]
        c = stair(tr, case.step, case.hold)
        p0 = ctrl.mrac.origin
        sp = np.array([p0[0] + c, p0[1] + (c if "y" in case.axes else 0.0),
                       state["hold"][2]])
        cmd = ctrl.update(t, vs, sp, state["yaw"])
        if not cmd.ok:
            s.send_position(state["hold"], state["yaw"])  # the FCC's fallback: PX4 hold
            return
        s.send_attitude(cmd.q_d, cmd.thrust)
        m = ctrl.mrac
        log["t"].append(tr)
        log["p"].append(vs.position[:2] - p0)
        log["pi"].append([m.x.x_i[0], m.y.x_i[0]])
        log["pr"].append([m.x.x_r[0], m.y.x_r[0]])
        log["c"].append(c)
        log["u"].append(ctrl.u.copy())
        log["w"].append(ctrl.w.copy())
        log["W"].append(np.concatenate([m.x.W_x_hat, m.y.W_x_hat]))

    sim.add_task(case.dt, task, "fcc-mrac")
    sim.run(0.3)
    sim.set_mode(NavState.OFFBOARD)
    state["hold"] = sim.estimate.position.copy()
    state["t0"] = sim.t
    ctrl.engage(vehicle_state(sim))
    sim.run(stair_duration(case.hold))
    arr = {k: np.asarray(v, dtype=float) for k, v in log.items()}
    return StairResult(case, arr["t"], arr["p"], arr["pi"], arr["pr"], arr["c"], arr["u"],
                       arr["w"], arr["W"], ctrl.reason)


def ch2_design(hedging: bool, gamma: float) -> MracDesign:
    """§2.4: omega_n = 4, zeta = 0.7, Q = I, bounds 1.8 / 0.65."""
    return MracDesign(omega_n=4.0, zeta=0.7, bounds=(1.8, 0.65), gamma=gamma, hedging=hedging)


def cases_2_1(steps, seed: int = 1, noise: bool = True) -> list[Case]:
    out = []
    for a in steps:
        out.append(Case(f"hedging g300 a={a:g}", "antx", "ch2", ch2_design(True, 300.0), a,
                        seed=seed, noise=noise, thesis="hedging"))
        out.append(Case(f"standard g100 a={a:g}", "antx", "ch2", ch2_design(False, 100.0), a,
                        seed=seed, noise=noise, thesis="standard"))
        out.append(Case(f"standard g300 a={a:g}", "antx", "ch2", ch2_design(False, 300.0), a,
                        seed=seed, noise=noise))
    return out


def oscillation(r: StairResult, window: float = 5.0) -> float:
    """Peak-to-peak of ``p - p_i`` [m] over the last ``window`` s (steady oscillation)."""
    if r.t.size == 0:
        return math.nan
    keep = r.t >= r.t[-1] - window
    d = (r.p - r.p_i)[keep, 0]
    return float(np.ptp(d))


def format_rows(results: list[StairResult], thesis: dict[str, tuple[float, float]]) -> str:
    lines = [f"{'case':<26}{'peak [m]':>10}{'RMS [m]':>10}{'thesis peak':>13}"
             f"{'thesis RMS':>12}{'late p2p x':>12}  fallback"]
    for r in results:
        th = thesis.get(r.case.thesis or "", (math.nan, math.nan))
        th_s = (f"{th[0]:>13.4f}{th[1]:>12.4f}" if math.isfinite(th[0])
                else f"{'-':>13}{'-':>12}")
        lines.append(f"{r.case.name:<26}{r.peak:>10.4f}{r.rms:>10.4f}{th_s}"
                     f"{oscillation(r):>12.4f}  {r.fallback or '-'}")
    return "\n".join(lines)


def save_figures(out: Path, results: list[StairResult], prefix: str) -> list[Path]:
    """Figs. 2.3-2.6 style: position vs ideal / modified reference per axis and W_x_hat."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in results:
        axes = r.case.axes
        fig, ax = plt.subplots(len(axes) + 1, 1, figsize=(8, 2.6 * (len(axes) + 1)),
                               sharex=True)
        for k, name in enumerate(axes):
            ax[k].plot(r.t, r.c, "k:", lw=0.8, label="command c")
            ax[k].plot(r.t, r.p_i[:, k], "g--", label="ideal reference x_i (2.18)")
            if r.case.mrac.hedging:
                ax[k].plot(r.t, r.p_r[:, k], "c-.", label="modified reference x_r (2.19)")
            ax[k].plot(r.t, r.p[:, k], "b", label="position")
            ax[k].set_ylabel(f"{'North x' if name == 'x' else 'East y'} [m]")
            ax[k].grid(True)
        ax[0].legend(fontsize=7, loc="upper right")
        ax[0].set_title(f"{r.case.name}: peak {r.peak:.4f} m, RMS {r.rms:.4f} m")
        for j, lab in enumerate(("x: W11", "x: W21", "y: W11", "y: W21")[: 2 * len(axes)]):
            ax[-1].plot(r.t, r.W[:, j], label=lab)
        ax[-1].set_ylabel("W_x_hat")
        ax[-1].set_xlabel("t [s]")
        ax[-1].legend(fontsize=7)
        ax[-1].grid(True)
        fig.tight_layout()
        path = out / f"{prefix}_{r.case.name.replace(' ', '_').replace('=', '')}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=float, nargs="+", default=[0.02, 0.05, 0.1, 0.2],
                   help="stair step sizes a [m] (0.02 0.05 0.1 0.2); 0.05 is documented")
    p.add_argument("--seed", type=int, default=1, help="simulation seed (1)")
    p.add_argument("--no-noise", action="store_true", help="noise-free sensors")
    p.add_argument("--workers", type=int, default=2, help="parallel runs (2)")
    p.add_argument("--out", type=Path, default=Path("runs/studies/table_2_1"),
                   help="directory for PNG figures (runs/studies/table_2_1)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    a = p.parse_args(argv)
    cases = cases_2_1(a.steps, a.seed, not a.no_noise)
    results = run_map(run_stair, cases, workers=a.workers)
    report(results, "Table 2.1 (SITL antx ch2, stair a*[0,1,2,1,0,-1,-2,-1,0] m in x and y, "
           "5 s holds); e^P of eq. (2.25)", THESIS_2_1, a.steps, "hedging g300",
           None if a.no_figures else a.out, "fig2_3-2_6")
    return 0


def report(results, title: str, thesis, steps, hedging: str, out, figures: str) -> None:
    """Print the table next to the thesis, the per-step verdict, and save the figures
    (``out`` None: no figures). Shared by Tables 2.1 and 2.2."""
    print(title)
    print(format_rows(results, thesis))
    print("(late p2p x: peak-to-peak of x - x_i over the last 5 s, a steady oscillation)")
    by = {r.case.name: r for r in results}
    for s in steps:
        h, m = by[f"{hedging} a={s:g}"], by[f"standard g100 a={s:g}"]
        ok = h.peak < m.peak and h.rms < m.rms
        print(f"  a = {s:g} m: hedging better on peak and RMS: {'yes' if ok else 'NO'}")
    if out is not None:
        doc = [r for r in results if math.isclose(r.case.step, DOCUMENTED_STEP)] or results[:3]
        for path in save_figures(out, doc, figures):
            print(f"  wrote {path}")


if __name__ == "__main__":
    sys.exit(main())

