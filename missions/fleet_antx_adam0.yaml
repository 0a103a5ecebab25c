# Two vehicles learning the eight at once in one lockstep arena (gcs fleet): ANT-X in the
# south half, ADAM-0 in the north half, each with its own learning; every vehicle flies as
# it would alone (gcs fly MEMBER --inprocess --seed SEED+i).
mission: fleet_antx_adam0
arena: flyart
members: [eight_antx_south.yaml, eight_adam0_north.yaml]
min_separation: 1.0   # m between the true positions; closer: every vehicle lands
seed: 0               # member i flies with seed + i
logging: {dir: runs}
