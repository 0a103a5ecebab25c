# S-ILC on the L1-augmented PX4 loop (thesis §10.4.1, Remark 55): the eight-shape of
# eq. (9.13) on ANT-X, Table 9.1's parameters at t_ILC = 0.05 s, the model of eq. (9.12)
# (= eq. 10.12: the L1 reference model is the nominal PX4 cascade, close to it; see
# docs/adaptive.md, "ILC on the L1 loop"). Same as eight_antx_silc.yaml but controller: l1.
mission: eight_antx_silc_l1
vehicle: antx
arena: flyart
trajectory:
  type: eight
  laps: 1
  ramp: 2.0
  time_scale: 1.0
  altitude: 2.0
controller: l1
learning:
  algorithm: s-ilc
  iterations: 5      # trials j = 0..4
  t_ilc: 0.05
  weights: {W_e: 1.0, W_du: 0.01, W_u: 0.0}
  smoother: {P0: 0.1, R: 0.01, Q: 0.1}   # Table 9.1, proposed approach
  model: {source: thesis}                # eq. (9.12) from the vehicle file
settle: {tolerance: 0.05, hold: 1.0, timeout: 30.0}   # Remark 54
between_iterations: hover
safety: {speed_limit: 3.0, margin: 0.3}
logging: {dir: runs}
seed: 0
