# ANT-X quadrotor (thesis Appendix A, §2.4, §9.4, §10.4).
name: antx
description: ANT-X 3-inch quadrotor of the FlyART arena
notes: >
  Thesis numbers: take-off weight 0.270 kg (App. A; §2.4 and §10.4.2 use 0.250 kg, see the
  ch2 profile), frame 0.2 x 0.2 x 0.04 m, motor-to-motor 0.16 m, 3-inch three-bladed props,
  3S LiPo, body drag c_D = 0.1 (§2.4). Derived here (the thesis gives none):
  inertia from a 0.222 kg central box 0.10 x 0.10 x 0.04 m plus four 12 g motor+prop masses
  at 0.08 m: Jxx = Jyy = 0.222 (0.1² + 0.04²)/12 + 0.048 (0.08/√2)² = 3.68e-4 kg m²,
  Jzz = 0.222 (2 · 0.1²)/12 + 0.048 · 0.08² = 6.77e-4 kg m².
  Thrust: a 3-inch 3S motor gives about 170 g static thrust at full speed; with
  Ω_max = 2500 rad/s, k_f = 1.655 N / 2500² = 2.648e-7 N s² (thrust-to-weight 2.5, hover
  at 40 % collective). Yaw torque ratio k_m = 0.006 m (small props: about 8 % of the
  diameter). Motor lag 15 ms up / 30 ms down (half of PX4's iris reference lag scaled to a
  3-inch rotor, slower spin-down as PX4's model).
default_profile: base
physics:
  mass: 0.270           # kg (App. A)
  inertia: [3.68e-4, 3.68e-4, 6.77e-4]   # kg m², derivation above
  arm_length: 0.08      # m, motor-to-motor 0.16 m / 2
  k_f: 2.648e-7         # N/(rad/s)²
  k_m: 0.006            # m, yaw torque = ±k_m F
  tau_up: 0.015         # s
  tau_down: 0.030       # s
  omega_max: 2500.0     # rad/s
  c_drag: 0.1           # N/(m/s)², thesis §2.4
  k_rotor_drag: 0.0
sensors:
  vision: {rate_hz: 100.0, position_std: 0.0005, yaw_std: 0.002, latency: 0.005}
  gps: {rate_hz: 10.0, position_std: 0.3, yaw_std: 0.02, latency: 0.1}
loops: {physics_hz: 1000.0, inner_hz: 250.0, outer_hz: 100.0}
setpoint_link:
  # The FCC streams position set-points at 20 Hz over MAVLink. In-process, this delay stands
  # for that path's latency plus the part of the identified 0.25 s delay of eq. (9.12) that
  # the arena's MAVLink/ROS/Wi-Fi chain adds; over a real MAVLink link set it to 0 and the
  # link's own latency takes over.
  delay: 0.11
  rate_hz: 20.0
  note: set-point transport delay modelled in-process (s)
px4:
  THR_MDL_FAC: 1.0      # rotor thrust is k_f Ω², motor command is Ω/Ω_max
  MPC_THR_HOVER: 0.40
  MC_ROLL_P: 6.5
  MC_PITCH_P: 6.5
  # rate loops: a unit torque command gives 720 rad/s² here (0.265 N m / Jxx), so P = 0.08
  # puts the rate crossover near 58 rad/s, below the 15 ms motor lag's corner
  MC_ROLLRATE_P: 0.08
  MC_ROLLRATE_I: 0.1
  MC_ROLLRATE_D: 0.001
  MC_PITCHRATE_P: 0.08
  MC_PITCHRATE_I: 0.1
  MC_PITCHRATE_D: 0.001
  MPC_XY_P: 0.90
  MPC_XY_VEL_P_ACC: 4.13
  MPC_XY_VEL_I_ACC: 1.0
  MPC_XY_VEL_D_ACC: 1.2
  EKF2_EV_CTRL: 11      # horizontal + vertical position + yaw from the mocap
  EKF2_HGT_REF: 3
  EKF2_EVP_NOISE: 0.01
  EKF2_EVA_NOISE: 0.05
  EKF2_NOAID_TOUT: 1000000
  MIS_TAKEOFF_ALT: 2.0
targets:
  position_loop:
    num: [0.08, 1.94]
    den: [1.0, 1.752, 2.01]
    delay: 0.25
    source: thesis eq. (9.12) / (10.12), set-point x_sp to position x, 20 Hz set-points
profiles:
  ch2:
    description: thesis Chapter 2 (§2.4) simulation set-up
    physics: {mass: 0.250}
    px4:
      MPC_THR_HOVER: 0.37
      MC_ROLL_P: 9.6
      MC_PITCH_P: 5.8
    targets:
      roll_bandwidth: 9.0
      pitch_bandwidth: 5.5
      position_loop: {num: null, den: null, delay: 0.0, source: ""}
