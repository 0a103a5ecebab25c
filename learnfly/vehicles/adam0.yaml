# ADAM-0 quadrotor (thesis Appendix A, §10.4).
name: adam0
description: ADAM-0 12-inch quadrotor of the FlyART arena
notes: >
  Thesis numbers: take-off weight 1.4 kg, frame 0.4 x 0.4 x 0.08 m, motor-to-motor 0.55 m,
  RCtimer HP2814 810 KV motors, 12-inch two-bladed props (1245), 3S LiPo. Derived here:
  inertia from a 1.0 kg central box 0.2 x 0.2 x 0.08 m plus four 0.1 kg motor+prop+ESC
  masses at 0.275 m: Jxx = Jyy = 1.0 (0.2² + 0.08²)/12 + 0.4 (0.275/√2)² = 0.0190 kg m²,
  Jzz = 1.0 (2 · 0.2²)/12 + 0.4 · 0.275² = 0.0369 kg m². Thrust: 810 KV on 3S spins a
  12x4.5 prop at about 8600 rpm (900 rad/s) giving about 1 kg static thrust, so
  k_f = 10 N / 900² = 1.235e-5 N s² (thrust-to-weight 2.9, hover at 34 %); k_m = 0.016 m;
  motor lag 35 ms up / 60 ms down (large props). Body drag scaled from the ANT-X's
  c_D = 0.1 by frontal area (4x): c_D = 0.4.
default_profile: base
physics:
  mass: 1.4
  inertia: [0.0190, 0.0190, 0.0369]
  arm_length: 0.275
  k_f: 1.235e-5
  k_m: 0.016
  tau_up: 0.035
  tau_down: 0.060
  omega_max: 900.0
  c_drag: 0.4
  k_rotor_drag: 0.0
sensors:
  vision: {rate_hz: 100.0, position_std: 0.0005, yaw_std: 0.002, latency: 0.005}
  gps: {rate_hz: 10.0, position_std: 0.3, yaw_std: 0.02, latency: 0.1}
loops: {physics_hz: 1000.0, inner_hz: 250.0, outer_hz: 100.0}
setpoint_link:
  delay: 0.115
  rate_hz: 20.0
  note: set-point transport delay modelled in-process (s), see antx.yaml
px4:
  THR_MDL_FAC: 1.0
  MPC_THR_HOVER: 0.343
  MC_ROLL_P: 6.5
  MC_PITCH_P: 6.5
  MC_ROLLRATE_P: 0.15
  MC_ROLLRATE_I: 0.2
  MC_ROLLRATE_D: 0.003
  MC_PITCHRATE_P: 0.15
  MC_PITCHRATE_I: 0.2
  MC_PITCHRATE_D: 0.003
  MPC_XY_P: 0.97
  MPC_XY_VEL_P_ACC: 5.0
  MPC_XY_VEL_I_ACC: 0.1
  MPC_XY_VEL_D_ACC: 1.73
  EKF2_EV_CTRL: 11
  EKF2_HGT_REF: 3
  EKF2_EVP_NOISE: 0.01
  EKF2_EVA_NOISE: 0.05
  EKF2_NOAID_TOUT: 1000000
  MIS_TAKEOFF_ALT: 2.0
targets:
  position_loop:
    num: [0.02, 1.97]
    den: [1.0, 1.92, 1.94]
    delay: 0.20
    source: thesis eq. (10.13), set-point x_sp to position x, 20 Hz set-points
