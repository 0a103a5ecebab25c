"""Lockstep across the arena's processes: one sim clock, no result that depends on load.

The protocol (``docs/contracts.md``, "Lockstep"), with the FCU simulator as the clock:

* the GCS **grants** sim time: ``learnfly/lockstep/grant`` carries the horizon ``t`` up to
  which the arena may run (the events *at* ``t`` wait for the next grant, as
  :meth:`fcu_sim.harness.Simulation.run` leaves them), and is repeated every
  :data:`KEEPALIVE_WALL` s of wall time as the GCS's sign of life;
* every :data:`IO_PERIOD` of sim time fcu-sim publishes the truth, sends its MAVLink
  telemetry and then a **tick marker** (NAMED_VALUE_INT :data:`TICK_NAME`, value = the IO
  tick number) on the FCC's link, and waits for the FCC's **done marker**
  (:data:`DONE_NAME`, same number) on the same link; everything the FCC sent between the
  two is applied at that tick. One UDP socket pair carries both directions in order, so
  the Zenoh and UDP paths cannot race: the FCC starts a tick only after the marker, the
  mocap's **done** for that tick (``learnfly/lockstep/<body>/mocap``) and a grant beyond
  it. Zenoh hands each subscriber's samples to its own thread, so one key's messages may
  overtake another's: every mark and grant carries the sender's counts of what it
  published (poses, commands, status, set-points), and a receiver waits for that many;
* when fcu-sim has run to the horizon it publishes **reached**
  (``learnfly/lockstep/<veh>/fcu``); the FCC publishes **paused**
  (``learnfly/lockstep/<veh>/fcc``) after the last tick before the horizon, behind its
  status and set-point records; the GCS's sim time moves to the horizon when it has both
  (and the mocap's done of that tick), so it has seen every message of the ticks before.

A participant that does not answer within :data:`SILENT_WALL` s of wall time is named
in one line and left out (``release``): the others go on free-running at ``--speed`` and
the failsafes land the vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from learnfly import keys
from learnfly.messages import decode_json, encode_json
from learnfly.payloads import PayloadError

IO_PERIOD = 0.004  # s of sim time: truth, telemetry, the FCC's tick (250 Hz)
TICK_NAME = "ls_tick"  # NAMED_VALUE_INT.name of fcu-sim's tick marker
DONE_NAME = "ls_done"  # NAMED_VALUE_INT.name of the FCC's done marker
KEEPALIVE_WALL = 0.5  # s of wall time between two repeats of the grant
SILENT_WALL = 5.0  # s of wall time without an answer: the participant is gone
STATUS_TICKS = 12  # the FCC's status every 12 IO ticks (0.048 s, 20.8 Hz of sim time)
HEARTBEAT_TICKS = 25  # the GCS's heartbeat every 25 IO ticks (0.1 s of sim time)

GRANT_KEY = f"{keys.ROOT}/lockstep/grant"


def fcu_key(vehicle: str) -> str:
    """``learnfly/lockstep/<veh>/fcu``: fcu-sim reached the granted horizon."""
    return f"{keys.ROOT}/lockstep/{keys.segment(vehicle)}/fcu"


def fcc_key(vehicle: str) -> str:
    """``learnfly/lockstep/<veh>/fcc``: the FCC finished the ticks before the horizon."""
    return f"{keys.ROOT}/lockstep/{keys.segment(vehicle)}/fcc"


def mocap_key(body: str) -> str:
    """``learnfly/lockstep/<body>/mocap``: the cameras published a tick's poses."""
    return f"{keys.ROOT}/lockstep/{keys.segment(body)}/mocap"


def marker(msg, name: str) -> int | None:
    """The tick number of a MAVLink tick / done marker called ``name`` (else None)."""
    if msg.get_type() != "NAMED_VALUE_INT":
        return None
    got = msg.name.decode(errors="replace") if isinstance(msg.name, bytes) else str(msg.name)
    return int(msg.value) if got.rstrip("\x00") == name else None


def io_tick(t: float) -> int:
    """The IO tick number of sim time ``t`` (a multiple of :data:`IO_PERIOD`)."""
    return round(t / IO_PERIOD)


def io_time(k: int) -> float:
    return k * IO_PERIOD


def _counts(m: dict, what: str) -> dict[str, int]:
    n = m.get("n", {})
    if not isinstance(n, dict) or not all(
            isinstance(k, str) and isinstance(v, int) and not isinstance(v, bool) and v >= 0
            for k, v in n.items()):
        raise PayloadError(f"lockstep {what}: n = {str(n)[:60]} must map names to counts >= 0",
                           reason="fields")
    return dict(n)


@dataclass(frozen=True)
class Grant:
    """The GCS lets the arena run up to ``t`` (``seq`` counts grants; ``release``: lockstep
    is over, free-run). ``n`` counts the commands the GCS has sent to each vehicle: an FCC
    starts a tick only once it has received as many (one subscriber's samples may overtake
    another's)."""

    t: float
    seq: int
    release: bool = False
    n: dict = field(default_factory=dict)

    def covers(self, t_event: float) -> bool:
        """An event at ``t_event`` may run (it is before the horizon, by half an IO tick:
        an event at the horizon itself waits)."""
        return self.release or t_event < self.t - 1e-9

    def encode(self) -> bytes:
        return encode_json(self.t, {"seq": self.seq, "release": self.release, "n": self.n})

    @classmethod
    def decode(cls, raw: bytes) -> Grant:
        m = decode_json(raw)
        t, seq, rel = m.get("t"), m.get("seq"), m.get("release", False)
        if not isinstance(t, int | float) or not isinstance(seq, int) or isinstance(seq, bool) \
                or seq < 0 or not isinstance(rel, bool):
            raise PayloadError(f"lockstep grant {str(m)[:80]}: needs t (s), seq (int >= 0), "
                               "release (bool)", reason="fields")
        return cls(float(t), seq, rel, _counts(m, "grant"))


def encode_mark(t: float, **n: int) -> bytes:
    """A reached / paused / mocap-done mark at sim time ``t`` with the sender's counts of
    published messages (``poses``, ``status``, ``setpoints``)."""
    return encode_json(t, {"n": n})


def decode_mark(raw: bytes) -> dict:
    """``{"t": sim time, "n": counts}`` of a mark (for :func:`learnfly.messages.receive`)."""
    m = decode_json(raw)
    t = m.get("t")
    if not isinstance(t, int | float) or not math.isfinite(t):
        raise PayloadError(f"lockstep mark without a finite t: {str(m)[:80]}",
                           reason="fields")
    return {"t": float(t), "n": _counts(m, "mark")}


__all__ = ["DONE_NAME", "GRANT_KEY", "Grant", "HEARTBEAT_TICKS", "IO_PERIOD", "KEEPALIVE_WALL",
           "SILENT_WALL", "STATUS_TICKS", "TICK_NAME", "decode_mark", "encode_mark", "fcc_key",
           "fcu_key", "io_tick", "io_time", "marker", "mocap_key"]
