"""The autopilot core: estimator + commander + PX4 cascade + allocation, clock-free.

The shell (the in-process harness, or the ``fcu-sim`` process) calls

* :meth:`Autopilot.inner_update` at the rate-loop rate with an IMU sample: attitude
  estimate, attitude P, rate PID, allocation -> motor commands (0..1);
* :meth:`Autopilot.outer_update` at the position-loop rate: position estimate, commander,
  position/velocity control -> attitude set-point;
* :meth:`Autopilot.on_position_fix` with each vision / GPS-like fix.
"""

from __future__ import annotations

import math

import numpy as np

from fcu_sim import kernels
from fcu_sim.commander import AttitudeSetpoint, Commander, Estimate
from fcu_sim.control.allocation import QuadXAllocator
from fcu_sim.control.attitude import AttitudeControl, thrust_to_attitude_t
from fcu_sim.control.filters import LowPass1p, derivative_lp1p_update
from fcu_sim.control.position import PositionControl, TrajectorySetpoint
from fcu_sim.control.rate import RateControl
from fcu_sim.estimator import Estimator
from fcu_sim.physics.sensors import PositionSample
from learnfly.px4 import NavState, ParamStore


class Autopilot:
    def __init__(self, params: ParamStore, rotor_positions: np.ndarray, rotor_spin: np.ndarray,
                 km: float, inner_hz: float, outer_hz: float, fixed_thrust: float | None = None):
        self.params = params
        self.inner_hz = inner_hz
        self.outer_hz = outer_hz
        self.estimator = Estimator(params)
        self.commander = Commander(params, outer_hz)
        self.position_control = PositionControl(params)
        self.attitude_control = AttitudeControl(params)
        self.rate_control = RateControl(params, inner_hz)
        self.allocator = QuadXAllocator(rotor_positions, rotor_spin, km, params)
        self.vel_dot_lpf = LowPass1p(outer_hz, 5.0)  # PX4: velocity derivative at 5 Hz
        self._prev_vel = np.zeros(4)  # the last velocity estimate and a "set" flag
        self.fixed_thrust = fixed_thrust  # the 2-DoF rig holds T_c = m g (thesis §2.5)
        # outputs kept for telemetry and logs
        self.q_sp = np.array([1.0, 0.0, 0.0, 0.0])
        self.thrust_sp = 0.0
        self.rate_sp = np.zeros(3)
        self.motors = np.zeros(4)
        self.active_setpoint: TrajectorySetpoint | AttitudeSetpoint | None = None
        self._body_rate_sp: np.ndarray | None = None
        self._yawspeed_ff = math.nan
        self._idle = True
        self._cmd = np.zeros(kernels.N_CMD)
        self._no_rates = np.zeros(3)

    @property
    def controlling(self) -> bool:
        """True while the controllers drive the motors (armed, with a set-point)."""
        return self.commander.armed and not self._idle

    @property
    def body_rate_control(self) -> bool:
        """True while offboard body rates drive the rate loop (no attitude set-point)."""
        return self._body_rate_sp is not None

    @property
    def collective_thrust(self) -> float:
        """The normalised collective thrust the allocator gets (the 2-DoF rig's is fixed)."""
        return self.thrust_sp if self.fixed_thrust is None else self.fixed_thrust

    # ---- position loop --------------------------------------------------------------
    def estimate(self) -> Estimate:
        st = self.estimator.status
        return Estimate(self.estimator.position, self.estimator.velocity, self.estimator.yaw,
                        st.local_position_valid, st.local_velocity_valid, st.attitude_valid)

    def outer_update(self, t: float) -> None:
        dt = 1.0 / self.outer_hz
        self.estimator.predict_position(t, dt)
        est = self.estimate()
        vel = est.velocity
        lpf = self.vel_dot_lpf
        derivative_lp1p_update(vel, self._prev_vel, lpf.alpha, lpf.state, dt)
        vel_dot = lpf.state[:3]  # the filter output (nothing else writes it this tick)
        sp = self.commander.update(t, est, self.thrust_sp)
        self.active_setpoint = sp
        self._body_rate_sp = None
        self._yawspeed_ff = math.nan
        if sp is None:
            self._go_idle()
            return
        self._idle = False
        if isinstance(sp, AttitudeSetpoint):
            self.position_control.reset_integral()
            if np.all(np.isfinite(sp.body_rates[:2])):
                self._body_rate_sp = np.where(np.isfinite(sp.body_rates), sp.body_rates, 0.0)
            else:
                self.q_sp = sp.q_d / np.linalg.norm(sp.q_d)
            self.thrust_sp = sp.thrust
            self._yawspeed_ff = sp.yawspeed_ff
            return
        tilt = None
        if self.commander.nav_state == NavState.AUTO_LAND:
            tilt = math.radians(self.params["MPC_TILTMAX_LND"])
        thr, ok = self.position_control.step(sp, est.position, vel, vel_dot, dt, tilt)
        if not ok:
            self._go_idle()
            return
        yaw_sp = sp.yaw if math.isfinite(sp.yaw) else est.yaw
        q_d, self.thrust_sp = thrust_to_attitude_t(thr[0], thr[1], thr[2], yaw_sp)
        self.q_sp = np.array(q_d)
        self._yawspeed_ff = sp.yawspeed
        if not math.isfinite(sp.yaw) and not math.isfinite(sp.yawspeed):
            self._yawspeed_ff = math.nan

    def _go_idle(self) -> None:
        self._idle = True
        self.thrust_sp = 0.0
        self.position_control.reset_integral()
        self.rate_control.reset()
        self.q_sp = self.estimator.q.copy()

    # ---- rate loop ------------------------------------------------------------------
    def kernel_args(self) -> tuple:
        """The state and parameters of the rate loop as the compiled step takes them
        (:mod:`fcu_sim.kernels`): the objects' own arrays, updated in place; the
        parameters are checked (and reloaded) here, so they are live between calls."""
        rc, att, est = self.rate_control, self.attitude_control, self.estimator
        rc.check_params()
        att.check_params()
        cmd = self._cmd
        cmd[kernels.CMD_ACTIVE] = self.commander.armed and not self._idle
        cmd[kernels.CMD_LANDED] = self.commander.landed_state == 1
        body_rates = self._body_rate_sp is not None
        cmd[kernels.CMD_BODY_RATE] = body_rates
        cmd[kernels.CMD_YAWSPEED_FF] = self._yawspeed_ff
        cmd[kernels.CMD_THRUST] = self.collective_thrust
        cmd[kernels.CMD_THR_MDL_FAC] = self.params["THR_MDL_FAC"]
        cmd[kernels.CMD_YAW_W] = att.yaw_w
        cmd[kernels.CMD_K_TILT] = est.K_TILT
        cmd[kernels.CMD_K_BIAS] = est.K_BIAS
        return ((est.q, est.gyro_bias, est.rates, est.acc_ned, est._acc),
                (rc.gyro_lpf.coef, rc.gyro_lpf.state, rc.dgyro_lpf.coef, rc.dgyro_lpf.state,
                 rc.prev_rate, rc.gains, rc.integral),
                (att.gain, att.rate_limit, np.asarray(self.q_sp, dtype=float),
                 self._body_rate_sp if body_rates else self._no_rates),
                (self.allocator.mix, self.allocator.saturation_positive,
                 self.allocator.saturation_negative),
                cmd, (self.motors, self.rate_sp))

    def inner_update(self, t: float, gyro: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """One rate-loop tick with an IMU sample (:func:`fcu_sim.kernels.inner_step`);
        returns the motor commands (0..1)."""
        kernels.inner_step(np.asarray(gyro, dtype=float), np.asarray(accel, dtype=float),
                           1.0 / self.inner_hz, *self.kernel_args())
        return self.motors.copy()

    # ---- sensors --------------------------------------------------------------------
    def on_position_fix(self, sample: PositionSample, source: str) -> bool:
        return self.estimator.fuse_position(sample, source)

    def on_heading(self, yaw: float) -> None:
        """Magnetometer-like heading (used when vision yaw is not fused)."""
        if not int(self.params["EKF2_EV_CTRL"]) & 8:
            self.estimator.fuse_yaw(yaw)
