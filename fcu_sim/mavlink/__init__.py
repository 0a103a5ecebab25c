"""PX4-compatible MAVLink endpoint of fcu_sim.

Pure parts (no sockets, no clocks): :mod:`.frames` (frame splitting), :mod:`.signing`
(MAVLink 2 signature check), :mod:`.setpoints` (offboard messages to set-points),
:mod:`.geodetic`, :mod:`.streams` (telemetry scheduling), :mod:`.telemetry` (message
builders) and :mod:`.endpoint` (message in -> actions on the simulation, replies out),
with its handlers grouped in :mod:`.services` and :mod:`.offboard`.
The shell is :mod:`.link` (UDP sockets) wired by :mod:`fcu_sim.process`.
"""
