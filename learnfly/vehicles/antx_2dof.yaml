# The ANT-X 2-DoF rig of thesis §2.5: the ANT-X on two linear guides, free only in pitch and
# along x (eqs. 2.26-2.27), collective thrust held at the hover value (T_c = m g).
extends: antx
name: antx_2dof
description: ANT-X on the 2-DoF test rig (pitch and longitudinal motion only)
notes: >
  Same airframe as antx.yaml. The rig removes roll, yaw, lateral and vertical motion; the
  autopilot holds the collective at MPC_THR_HOVER, so the thrust equals the weight as in
  §2.5. The pitch loop is tuned to the first-order bandwidth M_θ = 3 rad/s of §2.5.
physics:
  rig: pitch_x
px4:
  MC_PITCH_P: 3.1
  MC_ROLL_P: 3.1
targets:
  pitch_bandwidth: 3.0
  position_loop: {num: null, den: null, delay: 0.0, source: ""}
