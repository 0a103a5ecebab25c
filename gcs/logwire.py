"""What a run logs, wired once for both links (docs/architecture.md, principle 1).

Over Zenoh, :class:`gcs.process.GcsNode` writes what arrives on the wire; in-process,
:func:`wire_inprocess` writes the same channels from the arena on sim time: world truth,
mocap frames, FCC status, FCC set-points (``/fcc/<veh>/setpoint``, :class:`SetpointRecord`)
and the FCU telemetry digest (``/fcu/<veh>/telemetry``, the fields fcu-sim publishes on
``learnfly.keys.telemetry_key``). The simulation is read duck-typed: the GCS imports
nothing of fcu_sim here (tests/test_layers.py).

:class:`ShiftedLog` is a :class:`gcs.flightlog.FlightLog` seen from one arena whose sim
time starts at zero: it adds ``offset`` seconds, so the phases of a transfer mission follow
one another on the log's time axis.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from learnfly.records import IterationRecord, SetpointRecord

TELEMETRY_HZ = 50.0
STATUS_HZ = 20.0
MOCAP_PERIOD = 0.01  # s between two drains of the arena's mocap frames


class ShiftedLog:
    """``flog`` with every time stamp plus ``offset`` seconds."""

    def __init__(self, flog, offset: float):
        self.flog, self.offset = flog, float(offset)

    def event(self, t: float, text: str, **kw: Any) -> bool:
        return self.flog.event(t + self.offset, text, **kw)

    def mark_iteration(self, t: float, j: int, phase: str, **data: Any) -> bool:
        return self.flog.mark_iteration(t + self.offset, j, phase, **data)

    def log_iteration(self, rec: IterationRecord) -> bool:
        return self.flog.log_iteration(dataclasses.replace(rec, t=rec.t + self.offset))

    def log_truth(self, veh: str, t: float, *a: Any, **kw: Any) -> bool:
        return self.flog.log_truth(veh, t + self.offset, *a, **kw)

    def log_mocap(self, body: str, t: float, *a: Any, t_publish: float | None = None,
                  **kw: Any) -> bool:
        tp = None if t_publish is None else t_publish + self.offset
        return self.flog.log_mocap(body, t + self.offset, *a, t_publish=tp, **kw)

    def log_status(self, veh: str, t: float, data: dict) -> bool:
        return self.flog.log_status(veh, t + self.offset, data)

    def log_telemetry(self, veh: str, t: float, data: dict) -> bool:
        return self.flog.log_telemetry(veh, t + self.offset, data)

    def log_setpoint(self, veh: str, rec: SetpointRecord) -> bool:
        return self.flog.log_setpoint(veh, dataclasses.replace(rec, t=rec.t + self.offset))


def wire_inprocess(arena, flog, vehicle: str, truth_hz: float = 250.0) -> None:
    """Log ``arena`` (a :class:`gcs.inprocess.InProcessArena`) to ``flog`` on sim time."""
    sim = arena.sim

    def truth(sim, t: float) -> None:
        tr = sim.truth
        flog.log_truth(vehicle, t, tr.position, tr.quaternion, tr.velocity, tr.rates)

    sent_before = [-math.inf]

    def fcc(sim, t: float) -> None:
        flog.log_status(vehicle, t, arena.fcc.status())
        for s in arena.fcc.sent:
            if s.t > sent_before[0]:
                flog.log_setpoint(vehicle, s)
        if arena.fcc.sent:
            sent_before[0] = arena.fcc.sent[-1].t

    n_frames = [0]

    def mocap(sim, t: float) -> None:
        for f in arena.frames[n_frames[0]:]:
            flog.log_mocap(f.body, f.capture_time, f.position, f.quaternion, f.tracking_valid)
        n_frames[0] = len(arena.frames)

    def telemetry(sim, t: float) -> None:
        flog.log_telemetry(vehicle, t, arena.telemetry())

    sim.add_task(1.0 / truth_hz, truth, "log-truth")
    sim.add_task(1.0 / STATUS_HZ, fcc, "log-fcc")
    sim.add_task(MOCAP_PERIOD, mocap, "log-mocap")
    sim.add_task(1.0 / TELEMETRY_HZ, telemetry, "log-telemetry")


__all__ = ["ShiftedLog", "TELEMETRY_HZ", "wire_inprocess"]
