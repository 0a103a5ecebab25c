"""A batch of vehicles for Monte Carlo: N members (own parameters, bodies, seeds and
set-point streams) flown together by the compiled kernels of the single-vehicle harness.

::

    batch = Batch.hover([load_vehicle("antx")] * 100, seeds=range(100),
                        params={"MPC_XY_P": np.linspace(0.5, 1.5, 100)})
    batch.set_stream(targets, period_s=0.05)        # (N, M, 3) NED positions, 20 Hz
    rec = batch.run(20.0, record_every=0.01)        # (N, 2000, 17) true states

Each member is built as a :class:`fcu_sim.harness.Simulation` (the readable face: the
vehicle file, the ``ParamStore`` with its range checks, the filters, the seeded noise
generators) and its state arrays are stacked with the member as first axis, the body
(true state, rotor reference, parameters, wrenches, wind) in blocks of
:data:`~fcu_sim.physics.quadrotor.LANES` members stored member-innermost
(:mod:`fcu_sim.batch_pack`). :func:`fcu_sim.kernels.fly_batch` runs the blocks in parallel
over the cores (numba ``prange``), each block tick by tick (:func:`fcu_sim.kernels.fly_block`):
every member's events with the harness's own functions (the vision fix, the position loop,
the IMU sample and rate loop of :func:`fcu_sim.kernels.inner_tick`), then one RK4 step of
the whole block vectorised across the members (:func:`fcu_sim.physics.quadrotor.rk4_lanes`,
the same source as the single vehicle's RK4). Python runs only to refill the noise blocks
(every 2,048 IMU samples, 256 vision fixes) and to record.

What the batch omits against the full ``Simulation``: the commander (every member is armed
and in OFFBOARD with position/velocity/acceleration set-points; no arming checks, modes,
take-off, landing, land detector, failsafes, geofence, offboard-loss timeout), the GPS path
(vision-aided vehicles only), vision dropouts, user tasks, attitude/body-rate set-points,
parameter changes mid-run and the estimator's validity flags. See docs/performance.md.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numba
import numpy as np

from fcu_sim import kernels
from fcu_sim.batch_pack import from_blocks, member_state, sp_row, stack, to_blocks
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.harness import Simulation
from fcu_sim.physics.quadrotor import LANES
from fcu_sim.physics.sensors import NOISE_BLOCK, PositionSensor
from fcu_sim.vehicle import Vehicle, load_vehicle
from learnfly.px4 import NavState, ParamError

# A process that ran a parallel kernel on GNU OpenMP cannot fork (run_map's process pool,
# Dask's nanny): numba would pick it when present. "forksafe" picks TBB if installed, else
# the built-in workqueue, which is not thread-safe: _KERNEL_LOCK serialises the batch
# kernel between Python threads (one call already uses every core).
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "forksafe"
_KERNEL_LOCK = threading.Lock()

_STATE_GROUPS = ("body", "v_prev", "imu", "est", "rc", "att", "alloc", "cmd", "out", "kf",
                 "pc", "vision")


@dataclass
class _Refill:
    imu_rng: list[np.random.Generator]
    vision_rng: list[np.random.Generator]


class Batch:
    """N vehicles flown together (see the module docstring). Build it with
    :meth:`from_simulations` or :meth:`hover`; the state arrays (``x``, ``motors``, ...)
    have the member as first axis and stay readable between :meth:`run` calls (``x`` is a
    read-only copy of the blocked body state)."""

    def __init__(self, sims: Sequence[Simulation]):
        if not sims:
            raise ValueError("Batch: no members")
        first = sims[0]
        members = []
        for k, sim in enumerate(sims):
            where = f"Batch member {k} ({sim.vehicle.name}, seed {sim.seed})"
            if (sim._inner_period, sim._outer_period, sim._vis_period, sim.dt) != \
                    (first._inner_period, first._outer_period, first._vis_period, first.dt):
                raise ValueError(f"{where}: loop rates differ from member 0's; a batch runs "
                                 "one set of rates")
            if sim.tick != first.tick:
                raise ValueError(f"{where}: at tick {sim.tick}, member 0 at {first.tick}")
            members.append(member_state(sim, where))
        self.n = len(sims)
        self.dt = first.dt
        self.tick = first.tick
        self.periods = np.array([first._inner_period, first._outer_period, first._vis_period],
                                dtype=np.int64)
        self.rates_hz = {"physics_hz": 1.0 / first.dt,
                         "inner_hz": first.vehicle.rates.inner_hz,
                         "outer_hz": first.vehicle.rates.outer_hz,
                         "vision_hz": first.vehicle.vision.rate_hz}
        groups = {}
        for g in _STATE_GROUPS:
            if isinstance(members[0][g], tuple):
                groups[g] = tuple(stack(members, g, i) for i in range(len(members[0][g])))
            else:
                groups[g] = stack(members, g)
        # the body (state, rotor reference, parameters, wrenches, wind) in blocks of LANES
        # members, member innermost, for the vectorised RK4 (fcu_sim.batch_pack.to_blocks)
        groups["body"] = tuple(to_blocks(a) for a in groups["body"])
        self.n_blocks = groups["body"][0].shape[0]
        self._g = groups
        self.gravity = np.array([s.vehicle.body.gravity for s in sims])
        self.omega_max = np.array([s.vehicle.body.omega_max for s in sims])
        self.on_ground = np.array([[int(s.body.on_ground)] for s in sims], dtype=np.int64)
        self._refill = _Refill([s.imu.rng for s in sims], [s.vision.rng for s in sims])
        self.sp0 = np.array([self._initial_sp(s) for s in sims])
        self.stream = np.zeros((self.n, 0, kernels.SP_COLS))
        self.sp_timing = np.zeros(3, dtype=np.int64)
        self.sp_timing[1] = 1
        self.setpoint_delay = np.array([s.setpoint_delay for s in sims])

    @staticmethod
    def _initial_sp(sim: Simulation) -> np.ndarray:
        sp = sim.commander.offboard_sp
        if sim.commander.nav_state == NavState.OFFBOARD and isinstance(sp, TrajectorySetpoint):
            return sp_row(sp)
        return sp_row(TrajectorySetpoint.hold(sim.estimate.position, sim.estimate.yaw))

    # ---- construction ---------------------------------------------------------------
    @classmethod
    def from_simulations(cls, sims: Sequence[Simulation]) -> Batch:
        """Pack simulations (at the same tick, in OFFBOARD, their set-point links drained)
        into a batch. The batch copies their state and takes over their noise generators:
        do not run the simulations afterwards."""
        return cls(list(sims))

    @classmethod
    def hover(cls, vehicles: Vehicle | str | Sequence[Vehicle], seeds: Iterable[int],
              params: dict[str, Sequence[float]] | None = None,
              positions: np.ndarray | None = None, noise: bool = True) -> Batch:
        """Members hovering level at ``positions`` (N, 3) NED (default 2 m up), armed, in
        OFFBOARD holding there, rotors at hover speed; ``params`` maps a PX4 parameter name
        to one value per member (checked against its range)."""
        seeds = [int(s) for s in seeds]
        n = len(seeds)
        if isinstance(vehicles, str):
            vehicles = load_vehicle(vehicles)
        if isinstance(vehicles, Vehicle):
            vehicles = [vehicles] * n
        if len(vehicles) != n:
            raise ValueError(f"Batch.hover: {len(vehicles)} vehicles for {n} seeds")
        pos = np.tile([0.0, 0.0, -2.0], (n, 1)) if positions is None else \
            np.asarray(positions, dtype=float)
        if pos.shape != (n, 3) or not np.all(np.isfinite(pos)):
            raise ValueError(f"Batch.hover: positions must be finite, shape ({n}, 3), "
                             f"got {pos.shape}")
        values = {}
        for name, vals in (params or {}).items():
            arr = np.asarray(vals, dtype=float)
            if arr.shape != (n,):
                raise ValueError(f"Batch.hover: params[{name!r}] has shape {arr.shape}, "
                                 f"need ({n},): one value per member")
            values[name] = arr
        sims = []
        for k, (v, seed) in enumerate(zip(vehicles, seeds, strict=True)):
            x0 = np.zeros(17)
            x0[:3], x0[6] = pos[k], 1.0
            x0[13:17] = v.body.hover_omega()
            sim = Simulation(v, seed=seed, noise=noise, x0=x0)
            for name, arr in values.items():
                try:
                    sim.params.set(name, float(arr[k]), source=f"Batch.hover params[{k}]")
                except ParamError as exc:
                    raise ValueError(str(exc)) from None
            sim.body.on_ground = False
            sims.append(sim)
        batch = cls(sims)
        cmd = batch._g["cmd"]
        cmd[:, kernels.CMD_ACTIVE] = 1.0  # armed, in the air, controlling
        cmd[:, kernels.CMD_LANDED] = 0.0
        cmd[:, kernels.CMD_BODY_RATE] = 0.0
        cmd[:, kernels.CMD_YAWSPEED_FF] = np.nan
        cmd[:, kernels.CMD_THRUST] = [v.hover_thrust for v in vehicles]
        for k in range(n):
            batch.sp0[k] = sp_row(TrajectorySetpoint.hold(pos[k], 0.0))
        return batch

    # ---- set-points -----------------------------------------------------------------
    def set_stream(self, stream: np.ndarray, period_s: float = 0.05,
                   delay_s: float | None = None) -> None:
        """Stream set-points from now: ``stream`` (N, M, 3) NED positions, (N, M, 4) with
        yaw, or (N, M, 11) full rows (position, velocity, acceleration, yaw, yawspeed; NaN
        = not set), row ``j`` sent at ``j * period_s`` and delivered ``delay_s`` later
        (default: the vehicle's set-point link delay, which must be one value). The last
        row holds after the stream ends."""
        s = np.asarray(stream, dtype=float)
        if s.ndim != 3 or s.shape[0] != self.n or s.shape[2] not in (3, 4, kernels.SP_COLS):
            raise ValueError(f"Batch.set_stream: stream shape {s.shape}, need ({self.n}, M, "
                             f"3 | 4 | {kernels.SP_COLS})")
        rows = np.full(s.shape[:2] + (kernels.SP_COLS,), np.nan)
        rows[..., :3] = s[..., :3]
        if s.shape[2] == 4:
            rows[..., 9] = s[..., 3]
        elif s.shape[2] == kernels.SP_COLS:
            rows[:] = s
        if np.isinf(rows).any():
            raise ValueError("Batch.set_stream: infinite set-point values (NaN = not set)")
        axis_set = np.isfinite(rows[..., 0:3]) | np.isfinite(rows[..., 3:6]) | \
            np.isfinite(rows[..., 6:9])
        if not axis_set.all():
            k, j, a = (int(i[0]) for i in np.nonzero(~axis_set))
            raise ValueError(f"Batch.set_stream: member {k} row {j} axis {'xyz'[a]} has no "
                             "position, velocity or acceleration set")
        period = round(period_s / self.dt)
        if period < 1 or abs(period * self.dt - period_s) > 1e-9:
            raise ValueError(f"Batch.set_stream: period_s = {period_s:g} must be a whole "
                             f"number (>= 1) of physics ticks ({self.dt:g} s)")
        if delay_s is None:
            if np.ptp(self.setpoint_delay) > 0:
                raise ValueError("Batch.set_stream: the members' set-point delays differ; "
                                 "give delay_s")
            delay_s = float(self.setpoint_delay[0])
        if not (math.isfinite(delay_s) and delay_s >= 0):
            raise ValueError(f"Batch.set_stream: delay_s = {delay_s}, must be >= 0")
        self.stream = np.ascontiguousarray(rows)
        self.sp_timing[:] = (self.tick, period, round(delay_s / self.dt))

    # ---- time -----------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.tick * self.dt

    def run(self, seconds: float, record_every: float | None = None,
            threads: int | None = None) -> np.ndarray | None:
        """Advance every member by ``seconds``; with ``record_every`` return the true
        states (N, S, 17) sampled after each ``record_every`` (a whole number of ticks).
        ``threads`` caps the numba threads (default: all cores, at most one per block of
        LANES members)."""
        if not (math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"Batch.run: seconds = {seconds}, must be >= 0")
        # no more threads than blocks of members (one thread flies a block)
        cap = numba.config.NUMBA_NUM_THREADS if threads is None else int(threads)
        numba.set_num_threads(max(1, min(cap, self.n_blocks, numba.config.NUMBA_NUM_THREADS)))
        end = self.tick + round(seconds / self.dt)
        if record_every is None:
            self._run_to(end)
            return None
        step = round(record_every / self.dt)
        if step < 1:
            raise ValueError(f"Batch.run: record_every = {record_every:g} is below one tick")
        rec = []
        while self.tick < end:
            self._run_to(min(end, self.tick + step))
            rec.append(self.x)
        return np.stack(rec, axis=1) if rec else np.zeros((self.n, 0, 17))

    def _run_to(self, end: int) -> None:
        g = self._g
        ticks = np.full(self.n_blocks, self.tick, dtype=np.int64)
        status = np.zeros(self.n, dtype=np.int64)
        active = np.ones(self.n_blocks, dtype=np.bool_)
        while active.any():
            with _KERNEL_LOCK:
                kernels.fly_batch(ticks, end, self.on_ground, status, self.periods, self.dt,
                                  self.gravity, self.omega_max, g["body"], g["v_prev"],
                                  g["imu"], g["est"], g["rc"], g["att"], g["alloc"], g["cmd"],
                                  g["out"], g["kf"], g["pc"], g["vision"], self.stream, self.sp0,
                                  self.sp_timing, active)
            stopped = np.repeat(active, LANES)[:self.n]
            for k in np.flatnonzero(stopped & (status == kernels.STATUS_IMU_REFILL)):
                noise, index = g["imu"][0][k], g["imu"][1][k]
                rng = self._refill.imu_rng[k]
                for s in (2, 3, 0, 1):  # Imu.refill's order
                    noise[s] = rng.standard_normal((NOISE_BLOCK, 3))
                index[0] = 0
            for k in np.flatnonzero(stopped & (status == kernels.STATUS_VISION_REFILL)):
                g["vision"][0][k] = self._refill.vision_rng[k].standard_normal(
                    (PositionSensor.BLOCK, 4))
                g["vision"][1][k, 0] = 0
            active = ticks < end
        self.tick = end

    # ---- state ----------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        """True states (N, 17): position, velocity, quaternion, rates, rotor speeds (a
        read-only copy: the body is stored in blocks of LANES members, member innermost)."""
        x = from_blocks(self._g["body"][0], self.n)
        x.flags.writeable = False
        return x

    @property
    def estimate_position(self) -> np.ndarray:
        return self._g["kf"][0][:, :, 0].copy()

    @property
    def motors(self) -> np.ndarray:
        return self._g["out"][0]


# ---- Monte Carlo chunks (learnfly.parallel.run_map, Dask) ------------------------------
@dataclass(frozen=True)
class ChunkSpec:
    """One task of a Monte Carlo map: a chunk of members hovering at ``positions`` (default
    2 m up), flying ``stream`` ((n, M, 3 | 4 | 11), every ``stream_period`` s) for
    ``seconds``; ``params`` maps a PX4 name to one value per member, ``mass`` scales each
    member's mass (:meth:`Vehicle.perturbed`)."""

    vehicle: str
    seeds: tuple[int, ...]
    seconds: float
    params: dict[str, Sequence[float]] | None = None
    stream: np.ndarray | None = None
    stream_period: float = 0.05
    positions: np.ndarray | None = None
    mass: Sequence[float] | None = None
    record_every: float | None = None
    noise: bool = True
    threads: int | None = None


def fly_chunk(spec: ChunkSpec) -> dict:
    """Fly one chunk (a module-level function, picklable for ``run_map``/Dask). Returns
    ``seeds``, the final true ``x`` (n, 17), ``states`` (n, S, 17) with ``record_every``,
    ``vehicle_seconds`` and the wall/CPU seconds the flight took here."""
    import time

    v = load_vehicle(spec.vehicle)
    vehicles = [v] * len(spec.seeds) if spec.mass is None else \
        [v.perturbed(mass=float(m)) for m in spec.mass]
    batch = Batch.hover(vehicles, spec.seeds, spec.params, spec.positions, spec.noise)
    if spec.stream is not None:
        batch.set_stream(spec.stream, spec.stream_period)
    w0, c0 = time.perf_counter(), time.process_time()
    states = batch.run(spec.seconds, spec.record_every, spec.threads)
    return {"seeds": list(spec.seeds), "x": batch.x.copy(), "states": states,
            "vehicle_seconds": batch.n * spec.seconds,
            "wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0}


def compile_batch_kernel(vehicle: str = "antx") -> float:
    """Fly a throw-away batch of two members for 0.1 s, so that numba compiles (and caches)
    the batch kernel before a parallel run: its first compilation takes ~100 s on a 2-core
    machine, and processes started while it is not cached would each compile it again.
    Returns the wall seconds it took (a few when cached)."""
    import time

    w0 = time.perf_counter()
    Batch.hover(vehicle, seeds=range(2)).run(0.1)
    return time.perf_counter() - w0

