"""Closed-loop identification of a simulated vehicle, against the thesis' models.

``python -m fcu_sim.identify --vehicle antx [--profile ch2]`` flies the vehicle in-process
and prints

* the roll and pitch attitude loops, excited with a Schroeder-phased multisine on the
  attitude set-point in offboard attitude mode and fitted with a first-order model
  ``M/(s + M)`` (output error, thesis §2.2.4 / §2.4: M_φ = 9, M_θ = 5.5 rad/s);
* the set-point -> position loop, driven as the FCC drives it (position set-points at
  20 Hz through the set-point link), excited by a multisine whose lines sit on the
  frequency grid, against the identified model of the vehicle file (eqs. 9.12, 10.12,
  10.13): magnitude and phase error at every grid point.

A multisine puts all its power on the grid lines and over whole periods gives the
frequency response by a plain DFT, without leakage: the chirp / PRBS of the issue, in its
cleanest form for a fixed grid.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from fcu_sim.harness import Simulation
from fcu_sim.physics.rotation import euler_to_quat, quat_to_euler
from fcu_sim.vehicle import load_vehicle
from learnfly.px4 import NavState

POSITION_GRID = (0.2, 0.4, 0.6, 0.8, 1.0, 1.4, 1.8, 2.2, 2.6, 3.0)  # rad/s, multiples of 0.2
ATTITUDE_GRID = tuple(float(w) for w in (1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25))  # rad/s


def multisine(t: np.ndarray, omegas, amplitudes) -> np.ndarray:
    """Sum of sines with Schroeder phases (low crest factor)."""
    n = len(omegas)
    out = np.zeros_like(t, dtype=float)
    for k, (w, a) in enumerate(zip(omegas, amplitudes, strict=True)):
        phase = -math.pi * k * (k + 1) / n
        out += a * np.sin(w * t + phase)
    return out


def dft_response(t: np.ndarray, u: np.ndarray, y: np.ndarray, omegas) -> np.ndarray:
    """Frequency response Y(jω)/U(jω) at ``omegas`` over the whole record (integer periods)."""
    out = []
    for w in omegas:
        e = np.exp(-1j * w * t)
        out.append(np.sum(y * e) / np.sum(u * e))
    return np.array(out)


@dataclass(frozen=True)
class AttitudeFit:
    axis: str
    bandwidth: float  # rad/s, first-order fit
    target: float | None
    vaf: float  # variance accounted for by the fit, %

    @property
    def error(self) -> float | None:
        return None if not self.target else self.bandwidth / self.target - 1.0


def _first_order_response(u: np.ndarray, dt: float, M: float) -> np.ndarray:
    a = math.exp(-M * dt)
    y = np.zeros_like(u)
    for k in range(1, u.size):
        y[k] = a * y[k - 1] + (1 - a) * u[k - 1]
    return y


def _hover(sim: Simulation, altitude: float = 2.0) -> None:
    if sim.vehicle.body.rig:
        sim.arm(force=True)
        return
    sim.arm()
    sim.takeoff(altitude)
    sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    sim.run(4.0)


def identify_attitude(vehicle: str, profile: str | None, axis: str, seed: int = 0,
                      amplitude: float = 0.05, period: float = 2 * math.pi) -> AttitudeFit:
    """Fit ``M/(s+M)`` from the attitude set-point to the attitude on ``axis``."""
    sim = Simulation.create(vehicle, profile, seed=seed, setpoint_delay=0.0)
    _hover(sim)
    hover = sim.vehicle.hover_thrust
    omegas = ATTITUDE_GRID
    amps = [amplitude / math.sqrt(len(omegas))] * len(omegas)
    yaw0 = sim.estimate.yaw
    t0 = sim.t
    idx = 0 if axis == "roll" else 1

    def setpoint(t: float) -> tuple[np.ndarray, float]:
        a = float(multisine(np.array([t - t0]), omegas, amps)[0])
        angles = [0.0, 0.0, yaw0]
        angles[idx] = a
        return euler_to_quat(*angles), hover / max(math.cos(a), 0.5)

    log_t, log_u, log_y = [], [], []

    def task(s: Simulation, t: float) -> None:
        q, thr = setpoint(t)
        s.send_attitude(q, thr)
        log_t.append(t)
        log_u.append(quat_to_euler(q)[idx])
        log_y.append(quat_to_euler(s.body.quaternion)[idx])

    dt = 0.004
    sim.add_task(dt, task, "attitude-excitation")
    sim.run(0.3)
    sim.set_mode(NavState.OFFBOARD)
    sim.run(2 * period + 1.0)
    t = np.array(log_t)
    u = np.array(log_u)
    y = np.array(log_y)
    keep = t >= t[-1] - 2 * period  # drop the start-up transient
    u_k, y_k = u[keep], y[keep]
    u_k = u_k - u_k.mean()
    y_k = y_k - y_k.mean()

    def cost(M: float) -> float:
        yf = _first_order_response(u, dt, M)[keep]
        return float(np.sum((yf - yf.mean() - y_k) ** 2))

    res = minimize_scalar(cost, bounds=(0.5, 60.0), method="bounded")
    vaf = 100.0 * (1.0 - res.fun / float(np.sum(y_k**2)))
    target = sim.vehicle.targets.roll_bandwidth if axis == "roll" else \
        sim.vehicle.targets.pitch_bandwidth
    return AttitudeFit(axis, float(res.x), target, vaf)


@dataclass(frozen=True)
class PositionResponse:
    omegas: tuple[float, ...]
    measured: np.ndarray  # complex FRF
    target: np.ndarray | None

    @property
    def magnitude_error(self) -> np.ndarray:
        return np.abs(self.measured) / np.abs(self.target) - 1.0

    @property
    def phase_error_deg(self) -> np.ndarray:
        return np.degrees(np.angle(self.measured / self.target))


def target_response(vehicle, omegas) -> np.ndarray | None:
    tg = vehicle.targets
    if not tg.position_num:
        return None
    s = 1j * np.asarray(omegas)
    return np.polyval(tg.position_num, s) / np.polyval(tg.position_den, s) * \
        np.exp(-tg.position_delay * s)


def identify_position(vehicle: str, profile: str | None = None, seed: int = 0,
                      amplitude: float = 0.3, axis: int = 0,
                      omegas=POSITION_GRID) -> PositionResponse:
    """Frequency response from the position set-point to the true position on ``axis``."""
    sim = Simulation.create(vehicle, profile, seed=seed)
    _hover(sim)
    base = sim.estimate.position.copy()
    yaw = sim.estimate.yaw
    w0 = 0.2
    period = 2 * math.pi / w0
    # more power at low frequency, where the hover wander (~1 cm) would otherwise bias the
    # estimate; the set-point stays within ±``amplitude`` m
    weights = np.array([1.0 / math.sqrt(w / omegas[0]) for w in omegas])
    amps = list(amplitude * weights / weights.sum() * 1.6)
    rate = sim.vehicle.setpoint_link.rate_hz
    t_start = sim.t + 1.0
    log_t, log_u, log_y = [], [], []

    def setpoint(t: float) -> np.ndarray:
        p = base.copy()
        if t >= t_start:
            p[axis] += float(multisine(np.array([t - t_start]), omegas, amps)[0])
        return p

    def task(s: Simulation, t: float) -> None:
        sp = setpoint(t)
        s.send_position(sp, yaw)
        log_t.append(t - t_start)
        log_u.append(sp[axis] - base[axis])
        log_y.append(s.body.position[axis] - base[axis])

    sim.add_task(1.0 / rate, task, "position-excitation")
    sim.run(0.5)
    if not sim.set_mode(NavState.OFFBOARD):
        raise RuntimeError(f"offboard refused: {list(sim.commander.messages)[-1:]}")
    sim.run(1.0 + period * 3 + 0.1)
    t = np.array(log_t)
    u = np.array(log_u)
    y = np.array(log_y)
    keep = (t >= period) & (t < 3 * period - 1e-9)  # two whole periods after one settling
    measured = dft_response(t[keep], u[keep], y[keep], omegas)
    return PositionResponse(tuple(omegas), measured, target_response(sim.vehicle, omegas))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m fcu_sim.identify",
        description="Identify the closed loops of a simulated vehicle and compare them with "
                    "the thesis' models (attitude bandwidths, set-point -> position).")
    ap.add_argument("--vehicle", default="antx", help="vehicle name (fcu_sim/vehicles)")
    ap.add_argument("--profile", default=None, help="vehicle profile (e.g. ch2)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-attitude", action="store_true")
    ap.add_argument("--skip-position", action="store_true")
    ap.add_argument("--json", action="store_true", help="print JSON instead of tables")
    args = ap.parse_args(argv)
    veh = load_vehicle(args.vehicle, args.profile)
    report: dict = {"vehicle": veh.name, "profile": veh.profile}
    if not args.skip_attitude:
        fits = [identify_attitude(args.vehicle, args.profile, ax, args.seed)
                for ax in (("pitch",) if veh.body.rig else ("roll", "pitch"))]
        report["attitude"] = [asdict(f) | {"error": f.error} for f in fits]
        if not args.json:
            print(f"{veh.name} ({veh.profile}): attitude loops, first-order fit M/(s+M)")
            for f in fits:
                tgt = f"target {f.target:.2f} rad/s, error {100 * f.error:+.1f} %" \
                    if f.target else "no target"
                print(f"  {f.axis:5s}  M = {f.bandwidth:6.2f} rad/s  ({tgt}; VAF "
                      f"{f.vaf:.1f} %)")
    if not args.skip_position and not veh.body.rig:
        resp = identify_position(args.vehicle, args.profile, args.seed)
        rows = []
        for k, w in enumerate(resp.omegas):
            row = {"omega": w, "mag": float(abs(resp.measured[k])),
                   "phase_deg": float(np.degrees(np.angle(resp.measured[k])))}
            if resp.target is not None:
                row |= {"target_mag": float(abs(resp.target[k])),
                        "target_phase_deg": float(np.degrees(np.angle(resp.target[k]))),
                        "mag_err_pct": float(100 * resp.magnitude_error[k]),
                        "phase_err_deg": float(resp.phase_error_deg[k])}
            rows.append(row)
        report["position"] = rows
        if not args.json:
            print(f"{veh.name}: set-point -> position ({veh.targets.source or 'no target'})")
            print("  ω rad/s   |G|    ∠G deg  | target |G|  ∠G deg |  mag err %  phase err deg")
            for r in rows:
                line = f"  {r['omega']:5.2f}  {r['mag']:6.3f}  {r['phase_deg']:8.1f}"
                if "target_mag" in r:
                    line += (f"  |  {r['target_mag']:6.3f}  {r['target_phase_deg']:8.1f} |"
                             f"  {r['mag_err_pct']:+7.1f}  {r['phase_err_deg']:+8.1f}")
                print(line)
            if resp.target is not None:
                print(f"  worst: magnitude {np.max(np.abs(resp.magnitude_error)) * 100:.1f} %, "
                      f"phase {np.max(np.abs(resp.phase_error_deg)):.1f} deg "
                      f"(targets 15 %, 15 deg)")
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
