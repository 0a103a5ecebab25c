"""Deterministic in-process simulation: physics, sensors, estimator, cascade and user tasks
stepped at their own rates on sim time, with a small scripting API.

::

    sim = Simulation.create("antx", seed=1)
    sim.arm(); sim.takeoff(2.0); sim.run(8.0)
    sim.start_offboard()            # streams the current hold position first
    sim.send_position([1.0, 0.0, -2.0]); sim.run(5.0)
    print(sim.truth.position, sim.estimate.position)

Time is an integer count of physics ticks (1 kHz by default), so runs are exactly
repeatable; every noise source draws from a generator seeded from ``seed``. Tasks (the
FCC and GCS cores, scripted set-point streams) run at a period that is a multiple of the
tick. Between two Python-visible events (a position-loop, vision or GPS tick, a task, a
set-point delivery) the IMU, the rate-loop cascade and the physics run in one compiled
stretch (:mod:`fcu_sim.kernels`) on the objects' own state arrays.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from fcu_sim import kernels
from fcu_sim.autopilot import Autopilot
from fcu_sim.commander import AttitudeSetpoint
from fcu_sim.control.position import TrajectorySetpoint
from fcu_sim.physics.quadrotor import Quadrotor
from fcu_sim.physics.rotation import quat_to_euler
from fcu_sim.physics.sensors import Imu, ImuParams, PositionSensor
from fcu_sim.vehicle import Vehicle, load_vehicle
from learnfly.px4 import LandedState, NavState


@dataclass(frozen=True)
class Truth:
    t: float
    position: np.ndarray
    velocity: np.ndarray
    quaternion: np.ndarray
    rates: np.ndarray
    on_ground: bool

    @property
    def euler(self) -> tuple[float, float, float]:
        return quat_to_euler(self.quaternion)


@dataclass
class _Task:
    period: int
    next_tick: int
    fn: Callable[[Simulation, float], None]
    name: str


class Simulation:
    """One vehicle flying in-process. See the module docstring."""

    def __init__(self, vehicle: Vehicle, seed: int = 0, noise: bool = True,
                 x0: np.ndarray | None = None, setpoint_delay: float | None = None):
        self.vehicle = vehicle
        self.seed = seed
        self.params = vehicle.param_store()
        root = np.random.SeedSequence(seed)
        rng_imu, rng_vis, rng_gps = (np.random.default_rng(s) for s in root.spawn(3))
        rates = vehicle.rates
        self.dt = 1.0 / rates.physics_hz
        self.tick = 0
        self.body = Quadrotor(vehicle.body, x0)
        imu_p = vehicle.imu if noise else ImuParams().scaled(0.0)
        self.imu = Imu(imu_p, rates.inner_hz, rng_imu)
        vis_p, gps_p = vehicle.vision, vehicle.gps
        if not noise:
            vis_p = replace(vis_p, position_std=0.0, yaw_std=0.0)
            gps_p = replace(gps_p, position_std=0.0, yaw_std=0.0)
        self.vision = PositionSensor(vis_p, rng_vis)
        self.gps = PositionSensor(gps_p, rng_gps)
        self.vision_enabled = True  # the cameras see the vehicle (a dropout clears it)
        fixed = None
        if vehicle.body.rig:
            fixed = vehicle.hover_thrust
        self.autopilot = Autopilot(self.params, vehicle.body.rotor_positions,
                                   vehicle.body.rotor_spin, vehicle.body.k_m, rates.inner_hz,
                                   rates.outer_hz, fixed_thrust=fixed)
        self.autopilot.estimator.q = self.body.quaternion.copy()
        self.autopilot.estimator.x[:, 0] = self.body.position
        self.setpoint_delay = vehicle.setpoint_link.delay if setpoint_delay is None \
            else setpoint_delay
        self._link: deque[tuple[int, TrajectorySetpoint | AttitudeSetpoint]] = deque()
        self._tasks: list[_Task] = []
        self._inner_period = round(rates.physics_hz / rates.inner_hz)
        self._outer_period = round(rates.physics_hz / rates.outer_hz)
        self._vis_period = max(1, round(rates.physics_hz / vis_p.rate_hz))
        self._gps_period = max(1, round(rates.physics_hz / gps_p.rate_hz))
        self._event_periods = (self._outer_period, self._vis_period, self._gps_period)
        self._omega_ref = np.zeros(4)
        self._v_prev_imu = self.body.velocity.copy()
        self.rejected_setpoints = 0

    @classmethod
    def create(cls, vehicle: str = "antx", profile: str | None = None, **kw) -> Simulation:
        return cls(load_vehicle(vehicle, profile), **kw)

    # ---- time -----------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.tick * self.dt

    def add_task(self, period_s: float, fn: Callable[[Simulation, float], None],
                 name: str = "task", start_s: float | None = None) -> None:
        """Run ``fn(sim, t)`` every ``period_s`` (rounded to whole ticks)."""
        period = max(1, round(period_s / self.dt))
        start = self.tick if start_s is None else round(start_s / self.dt)
        self._tasks.append(_Task(period, start, fn, name))

    def remove_task(self, name: str) -> None:
        self._tasks = [t for t in self._tasks if t.name != name]

    def run(self, seconds: float) -> None:
        """Advance sim time by ``seconds``."""
        end = self.tick + round(seconds / self.dt)
        while self.tick < end:
            self._step_until(end)

    def run_until(self, predicate: Callable[[Simulation], bool], timeout: float,
                  check_every: float = 0.05) -> bool:
        """Run until ``predicate(sim)`` holds (checked every ``check_every`` s) or timeout."""
        end = self.t + timeout
        while self.t < end - 1e-9:
            if predicate(self):
                return True
            self.run(min(check_every, end - self.t))
        return predicate(self)

    def _next_event(self, end: int) -> int:
        """The next tick after this one at which Python runs (:meth:`_events`): a position
        loop, vision or GPS tick, a user task, a set-point delivery, or ``end``."""
        tick = self.tick
        nxt = end
        for period in self._event_periods:
            due = (tick // period + 1) * period
            if due < nxt:
                nxt = due
        late = False  # a task or set-point that came due during this tick's events runs
        for task in self._tasks:  # at the next rate-loop tick, as it always has
            if task.next_tick > tick:
                if task.next_tick < nxt:
                    nxt = task.next_tick
            else:
                late = True
        if self._link:
            due = self._link[0][0]
            if due > tick:
                if due < nxt:
                    nxt = due
            else:
                late = True
        if late:
            due = (tick // self._inner_period + 1) * self._inner_period
            if due < nxt:
                nxt = due
        return nxt

    def _step_until(self, end: int) -> None:
        """Run this tick's Python events, then the compiled step up to the next one."""
        self._events()
        self._advance(self._next_event(end))

    def _advance(self, end: int) -> None:
        """IMU, rate loop and physics from :attr:`tick` to ``end`` in compiled code
        (:func:`fcu_sim.kernels.advance`); the state stays in the objects' arrays."""
        b, ap = self.body, self.autopilot
        body = (b.x, self._omega_ref, b.params.kernel_params, b.f_ext, b.tau_ext, b.wind)
        imu = self.imu
        imu_args = (imu.noise, imu.index, imu.gains, imu.gyro_bias, imu.accel_bias)
        args = ap.kernel_args()
        g, omega_max = self.vehicle.body.gravity, self.vehicle.body.omega_max
        while self.tick < end:
            tick, on_ground = kernels.advance(self.tick, end, self._inner_period, self.dt, body,
                                              self._v_prev_imu, g, omega_max, imu_args, *args)
            if on_ground >= 0:
                b.on_ground = bool(on_ground)
            self.tick = tick
            if tick < end:
                imu.refill()

    def _events(self) -> None:
        tick = self.tick
        t = tick * self.dt
        ap = self.autopilot
        link = self._link
        while link and link[0][0] <= tick:
            if not ap.commander.offboard_setpoint(t, link.popleft()[1]):
                self.rejected_setpoints += 1
        vis = tick % self._vis_period == 0 and self.vision_enabled
        gps = tick % self._gps_period == 0
        if vis or gps:
            yaw = quat_to_euler(self.body.quaternion)[2]
            if vis:
                for s in self.vision.poll(t, self.body.position.copy(), yaw):
                    ap.on_position_fix(s, "vision")
            if gps:
                for s in self.gps.poll(t, self.body.position.copy(), yaw):
                    ap.on_position_fix(s, "gps")
                    ap.on_heading(s.yaw)
        if self._tasks:
            for task in list(self._tasks):
                if task.next_tick <= tick:
                    task.next_tick += task.period
                    task.fn(self, t)
        if tick % self._outer_period == 0:
            ap.outer_update(t)

    # ---- scripting API --------------------------------------------------------------
    @property
    def truth(self) -> Truth:
        b = self.body
        return Truth(self.t, b.position.copy(), b.velocity.copy(), b.quaternion.copy(),
                     b.rates.copy(), bool(b.on_ground))

    @property
    def estimate(self):
        return self.autopilot.estimate()

    @property
    def commander(self):
        return self.autopilot.commander

    @property
    def armed(self) -> bool:
        return self.commander.armed

    @property
    def nav_state(self) -> NavState:
        return self.commander.nav_state

    @property
    def landed_state(self) -> LandedState:
        return self.commander.landed_state

    def warm_up(self, seconds: float = 1.0) -> None:
        """Let the estimator converge on the ground before arming."""
        self.run(seconds)

    def arm(self, force: bool = False) -> bool:
        if self.t < 0.5:
            self.warm_up(0.5 - self.t)
        return self.commander.arm(self.t, force)[0]

    def disarm(self, force: bool = False) -> bool:
        return self.commander.disarm(self.t, force)[0]

    def takeoff(self, altitude: float = math.nan) -> bool:
        return self.commander.takeoff(self.t, altitude)[0]

    def land(self) -> bool:
        return self.commander.land(self.t)[0]

    def hold(self) -> bool:
        return self.commander.set_mode(NavState.AUTO_LOITER, self.t)[0]

    def set_mode(self, mode: NavState) -> bool:
        return self.commander.set_mode(mode, self.t)[0]

    def send(self, sp: TrajectorySetpoint | AttitudeSetpoint, delayed: bool = True) -> None:
        """Send an offboard set-point through the modelled set-point link (``delayed``) or
        straight to the commander (at its next tick)."""
        delay = self.setpoint_delay if delayed else 0.0
        self._link.append((self.tick + round(delay / self.dt), sp))

    def send_position(self, position_ned, yaw: float = math.nan) -> None:
        self.send(TrajectorySetpoint.hold(np.asarray(position_ned, dtype=float), yaw))

    def send_attitude(self, q_d, thrust: float) -> None:
        self.send(AttitudeSetpoint(np.asarray(q_d, dtype=float), float(thrust)))

    def stream_position(self, fn: Callable[[float], np.ndarray], rate_hz: float = 20.0,
                        yaw: float = 0.0, name: str = "offboard") -> None:
        """Stream ``fn(t)`` as position set-points at ``rate_hz`` (replacing a stream of the
        same name)."""
        self.remove_task(name)
        self.add_task(1.0 / rate_hz, lambda sim, t: sim.send_position(fn(t), yaw), name)

    def start_offboard(self, rate_hz: float = 20.0) -> bool:
        """Stream the current hold position, wait for the stream, switch to OFFBOARD."""
        hold = self.estimate.position.copy()
        yaw = self.estimate.yaw
        self.stream_position(lambda t: hold, rate_hz, yaw)
        self.run(self.setpoint_delay + 0.2)
        return self.set_mode(NavState.OFFBOARD)


def compile_kernels(vehicle: str = "antx") -> float:
    """Fly a short throw-away flight so that every jitted kernel is compiled (and cached by
    numba) before a real-time loop starts: a first compilation mid-flight would stall the
    simulation for seconds. Returns the wall seconds it took."""
    import time

    w0 = time.perf_counter()
    sim = Simulation.create(vehicle, seed=0)
    sim.arm(force=True)
    sim.takeoff(1.0)
    sim.run(1.5)
    sim.start_offboard()
    sim.run(0.5)
    sim.send_attitude(sim.body.quaternion.copy(), sim.vehicle.hover_thrust)
    sim.run(0.2)
    return time.perf_counter() - w0
