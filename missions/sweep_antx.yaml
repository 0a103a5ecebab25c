# Monte Carlo of the §9.4 mission (eight_antx_silc.yaml) over perturbed ANT-X vehicles:
# `gcs sweep missions/sweep_antx.yaml`. The learning model stays eq. (9.12) of the nominal
# vehicle; only the simulated body, the wind and the mocap noise change (docs/sweep.md).
# Without its sweep: section this is a plain mission (`gcs fly` ignores the section).
mission: sweep_antx
vehicle: antx
arena: flyart
trajectory:
  type: eight
  laps: 1
  ramp: 2.0
  time_scale: 1.0
  altitude: 2.0
controller: px4
learning:
  algorithm: s-ilc
  iterations: 3
  t_ilc: 0.05
  weights: {W_e: 1.0, W_du: 0.01, W_u: 0.0}
  smoother: {P0: 0.1, R: 0.01, Q: 0.1}
  model: {source: thesis}
settle: {tolerance: 0.05, hold: 1.0, timeout: 30.0}
between_iterations: hover
safety: {speed_limit: 3.0, margin: 0.3}
logging: {dir: runs}
seed: 0
sweep:
  runs: 32               # perturbed vehicles; run i flies with sim seed `seed + i`
  trials: 3              # learning trials per run (default: learning.iterations)
  seed: 0                # draws of run i: numpy default_rng([sweep.seed, i])
  converged_below: 0.05  # m: a run converged if its last e_pos is below this
  truth_hz: 50.0         # truth logging rate of each run's MCAP
  perturb:               # uniform on [low, high]
    mass: [0.85, 1.15]          # x physics.mass (a payload of up to +15 %)
    inertia: [0.8, 1.2]         # x each principal inertia
    k_f: [0.9, 1.1]             # x motor thrust constant
    c_drag: [0.5, 2.0]          # x body drag
    wind: [0.0, 1.0]            # m/s steady horizontal wind, random direction
    mocap_noise: [0.0002, 0.002]   # m mocap position std (flyart: 0.0005)
