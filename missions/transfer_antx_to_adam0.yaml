# Thesis §10.4, Algorithm 4, Tables 10.3-10.4: learn the eight-shape on ANT-X (source) with
# S-ILC until e_pos < 5 cm, transfer the learnt set-points to ADAM-0 (target, stock PX4) with
# the H-infinity maps of eqs. (10.14)-(10.15) computed from eqs. (10.12)-(10.13), and fly
# ADAM-0 with the nominal map, the uncertainty-aware map and without transfer.
# Run: gcs transfer missions/transfer_antx_to_adam0.yaml   (in-process, sim time)
mission: transfer_antx_to_adam0
arena: flyart
trajectory:
  type: eight
  laps: 1
  ramp: 2.0
  time_scale: 1.0
  altitude: 2.0
learning:                 # S-ILC on both drones, Table 9.1 parameters, t_ILC = 0.05 s
  algorithm: s-ilc
  t_ilc: 0.05
  weights: {W_e: 1.0, W_du: 0.01, W_u: 0.0}
  smoother: {P0: 0.1, R: 0.01, Q: 0.1}
  model: {source: thesis} # each vehicle's identified loop (eqs. 10.12 / 10.13)
source:
  vehicle: antx
  # §10.4.1 flies the source L1-augmented: that is transfer_antx_l1_to_adam0.yaml. This
  # file keeps the source on stock PX4, the baseline beside it (docs/transfer.md).
  controller: px4
  iterations: 5           # N_S: at most this many S-ILC trials ...
  e_pos_target: 0.05      # ... stopping once e_pos < 5 cm (Table 10.3)
  learnt: next            # u_1^L = U_{j+1}, the update after the last trial (Algorithm 4)
target:
  vehicle: adam0
  controller: px4         # stock controller (§10.4.1)
  iterations: 3           # N_T trials per case
  cases: [no_tl, nominal, uncertain]   # Table 10.4's rows
transfer:
  structure: {num: 3, den: 3}          # eqs. (10.14)-(10.15)
  weight: {dc_gain: 40.0, crossover: 2.0, hf_gain: 0.99}   # makeweight(40, 2, 0.99), §10.3
  uncertainty: {num: 0.15, den: 0.10, samples: 100, seed: 1}   # on the target model, §10.4.4
  hold: foh               # the table read as linear between samples, zero initial state
  tiebreak: none          # pure eq. (10.7)
settle: {tolerance: 0.05, hold: 1.0, timeout: 30.0}
safety: {speed_limit: 3.0, margin: 0.3}
logging: {dir: runs}
seed: 0
