# An identification flight only: hover, excite the closed loop around the start point, fit
# a model (gcs.learning.sysid) and fly no learning (learning.algorithm: none). The fitted
# model is reported on the console and in the log's /events.
mission: identify_antx
vehicle: antx
arena: flyart
trajectory:
  type: eight
  laps: 1
  altitude: 2.0
controller: px4
learning:
  algorithm: none
  iterations: 1
  t_ilc: 0.05
  model: {source: identified}
settle: {tolerance: 0.05, hold: 1.0, timeout: 30.0}
safety: {speed_limit: 3.0, margin: 0.3}
logging: {dir: runs}
seed: 0
