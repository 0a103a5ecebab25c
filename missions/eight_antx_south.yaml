# The default eight (eight_antx_silc.yaml) flown 2.5 m south of the arena centre, for the
# fleet mission fleet_antx_adam0.yaml (it flies alone just as well).
mission: eight_antx_south
vehicle: antx
arena: flyart
trajectory:
  type: eight
  laps: 1
  ramp: 2.0          # s to reach full speed and to stop (Fig. 9.7's acceleration phases)
  time_scale: 1.0
  altitude: 2.0      # z_d = -2 (eq. 9.13)
  center: [-2.5, 0.0]
controller: px4
learning:
  algorithm: s-ilc
  iterations: 3      # trials j = 0, 1, 2 (Table 9.4)
  t_ilc: 0.05
  weights: {W_e: 1.0, W_du: 0.01, W_u: 0.0}
  smoother: {P0: 0.1, R: 0.01, Q: 0.1}   # Table 9.1, proposed approach
  model: {source: thesis}                # eq. (9.12) from the vehicle file
settle: {tolerance: 0.05, hold: 1.0, timeout: 30.0}   # Remark 54
between_iterations: hover
safety: {speed_limit: 3.0, margin: 0.3}
logging: {dir: runs}
start: [-2.5, 0.0]  # where the vehicle stands at t = 0 (N, E)
seed: 0
