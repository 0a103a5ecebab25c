# The FlyART indoor arena of Politecnico di Milano (thesis Appendix A).
name: flyart
description: FlyART flight arena, 12 OptiTrack cameras, mocap streamed to the drones at 100 Hz
flight_volume:            # NED metres around the arena origin (thesis: 12 m x 6 m x 4 m)
  north: [-6.0, 6.0]
  east: [-3.0, 3.0]
  down: [-4.0, 0.0]
geodetic_origin:          # of the arena origin, for GLOBAL_POSITION_INT / HOME_POSITION
  lat_deg: 45.50298
  lon_deg: 9.15640
  alt_m: 122.0
mocap:
  rate_hz: 100.0          # the arena streams 100 Hz to the drones (Motive allows 30-240)
  latency: 0.005          # s, capture to publish
  position_std: 0.0005    # m per axis (OptiTrack: sub-millimetre)
  attitude_std: 0.002     # rad per axis
  dropout_probability: 0.0  # chance that a frame of a body is lost
  occlusions: []          # scheduled dropouts: [{body: antx, start: 12.0, duration: 0.5}]
bodies:                   # rigid body name -> vehicle name
  antx: antx
  adam0: adam0
