"""A real motion-capture system as the arena's pose source (``gcs mocap --source
motioncapture:TYPE``): OptiTrack, Vicon, Qualisys, VRPN, ... through the ``motioncapture``
package (libmotioncapture's Python bindings, an optional extra: ``pip install
learnfly[mocap]``), publishing the same Zenoh contract as the emulator
(``learnfly/mocap/<body>/pose``, :func:`learnfly.messages.encode_mocap`, with source info
for the FCC's pose guard).

Frames. The arena's world frame is NED and its bodies' frame FRD (docs/contracts.md); a
mocap system streams its own convention. :data:`FRAMES` names the conversions: ``ned``
(world NED, body FRD: as is), ``nwu`` (world x north, y west, z up; body FLU) and ``enu``
(world x east, y north, z up; body FLU). A position p and an attitude R (body to world) map
to ``C_w p`` and ``C_w R C_b`` with the constant matrices of the convention.

Time. ``capture_time`` is the mocap host's monotonic clock in seconds since the source
started (a real system has no sim time). A rigid body the system streams with a
non-finite pose (lost tracking) is not published; the FCU then coasts and fails safe as for
a dropout. Bodies are named as in the mocap software unless ``--source-body NAME=BODY``
maps them.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from learnfly import keys
from learnfly import messages as msg
from learnfly.geometry import dcm_to_quat, quat_to_dcm
from learnfly.payloads import PayloadError
from learnfly.transport import open_session

log = logging.getLogger("mocap")

_FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])
# world-frame conversion into NED, body-frame conversion into FRD
FRAMES: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "ned": (np.eye(3), np.eye(3)),
    "nwu": (np.diag([1.0, -1.0, -1.0]), _FLU_TO_FRD),
    "enu": (np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]), _FLU_TO_FRD),
}


class MocapSourceError(ValueError):
    """A source that cannot be opened (one line: what and how to fix it)."""


def to_arena(position, quaternion, frame: str) -> tuple[np.ndarray, np.ndarray]:
    """A pose in the mocap system's ``frame`` (position; quaternion [w, x, y, z], body to
    world) as the arena's (NED position; FRD-body-to-NED quaternion, w >= 0)."""
    if frame not in FRAMES:
        raise MocapSourceError(f"--source-frame {frame!r}: must be one of {sorted(FRAMES)}")
    c_w, c_b = FRAMES[frame]
    p = c_w @ np.asarray(position, float)
    R = c_w @ quat_to_dcm(np.asarray(quaternion, float)) @ c_b.T
    q = dcm_to_quat(R)
    return p, (q if q[0] >= 0 else -q)


@dataclass
class SourceOptions:
    """``--source motioncapture:TYPE`` with its ``--source-opt KEY=VALUE`` (the
    ``motioncapture.connect`` configuration, e.g. ``hostname=10.0.0.2``)."""

    kind: str
    config: dict[str, str] = field(default_factory=dict)
    frame: str = "ned"
    bodies: dict[str, str] = field(default_factory=dict)  # mocap name -> arena body

    @staticmethod
    def parse(source: str, opts: list[str], frame: str, bodies: list[str]) -> SourceOptions:
        prefix, _, kind = source.partition(":")
        if prefix != "motioncapture" or not kind:
            raise MocapSourceError(f"--source {source!r}: use 'emulator' or "
                                   "'motioncapture:TYPE' (TYPE: optitrack, vicon, qualisys, "
                                   "vrpn, nokov, motionanalysis, mock, ...)")
        if frame not in FRAMES:
            raise MocapSourceError(f"--source-frame {frame!r}: must be one of {sorted(FRAMES)}")

        def pairs(items: list[str], flag: str) -> dict[str, str]:
            out = {}
            for item in items:
                k, sep, v = item.partition("=")
                if not sep or not k or not v:
                    raise MocapSourceError(f"{flag} {item!r}: expected KEY=VALUE")
                out[k] = v
            return out
        mapping = pairs(bodies, "--source-body")
        for body in mapping.values():
            try:
                keys.segment(body)
            except PayloadError as exc:
                raise MocapSourceError(f"--source-body: {exc}") from None
        return SourceOptions(kind, pairs(opts, "--source-opt"), frame, mapping)


def connect(opts: SourceOptions):
    """The ``motioncapture`` system of ``opts`` (MocapSourceError: not installed, or the
    system cannot be reached)."""
    try:
        import motioncapture
    except ImportError:
        raise MocapSourceError("--source motioncapture needs the motioncapture package: "
                               "pip install 'learnfly[mocap]'") from None
    try:
        return motioncapture.connect(opts.kind, dict(opts.config))
    except Exception as exc:  # noqa: BLE001 - the bindings raise RuntimeError and others
        raise MocapSourceError(f"motioncapture {opts.kind!r} with {opts.config}: {exc}") \
            from None


class RealMocapNode:
    """The Zenoh hub with poses from a real mocap system (see the module docstring)."""

    def __init__(self, opts: SourceOptions, listen: list[str], secret=None,
                 allow_remote: bool = False):
        self.opts = opts
        self.listen = listen
        self.secret = secret
        self.allow_remote = allow_remote
        self.published = 0
        self.skipped: Counter[str] = Counter()  # frames not published, per reason
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self.truth_wall = self._t0  # wall time of the newest frame (the orphan watch's)

    def start(self) -> RealMocapNode:
        self.mocap = connect(self.opts)
        self.session = open_session(listen=self.listen, secret=self.secret,
                                    allow_remote=self.allow_remote)
        self.pubs: dict[str, object] = {}
        self._sn = iter(range(1 << 62))
        self._thread = threading.Thread(target=self._run, name="mocap-source", daemon=True)
        self._thread.start()
        log.info("zenoh hub listening on %s; poses from motioncapture %r (frame %s)",
                 self.listen, self.opts.kind, self.opts.frame)
        return self

    def _publisher(self, name: str):
        if name not in self.pubs:
            body = self.opts.bodies.get(name, name)
            self.pubs[name] = self.session.declare_publisher(keys.mocap_key(body))
            log.info("tracking %r as body %r on %s", name, body, keys.mocap_key(body))
        return self.pubs[name]

    def poll(self) -> int:
        """Wait for the next frame of the system and publish its rigid bodies: how many."""
        self.mocap.waitForNextFrame()
        self.truth_wall = time.monotonic()
        t = self.truth_wall - self._t0
        n = 0
        for name, rb in self.mocap.rigidBodies.items():
            r = rb.rotation
            pos, quat = np.asarray(rb.position, float), np.array([r.w, r.x, r.y, r.z], float)
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))) or \
                    not math.isclose(float(np.linalg.norm(quat)), 1.0, abs_tol=1e-3):
                self.skipped["not tracked"] += 1
                continue
            try:
                pub = self._publisher(name)
            except PayloadError as exc:  # a name that cannot be a key segment
                self.skipped["bad name"] += 1
                log.warning("%s", exc)
                continue
            p, q = to_arena(pos, quat, self.opts.frame)
            info = _source_info(pub, next(self._sn))
            pub.put(msg.encode_mocap(t, p, q, True), source_info=info)
            self.published += 1
            n += 1
        return n

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.poll()
            except Exception as exc:  # noqa: BLE001 - a broken system: say it, keep trying
                self.skipped["source error"] += 1
                log.warning("motioncapture frame failed: %s", exc)
                self._stop.wait(0.5)

    def announce(self) -> None:
        """(The emulator's lockstep mark; a real system has no lockstep.)"""

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.session.close()


def _source_info(pub, sn: int):
    try:
        import zenoh

        return zenoh.SourceInfo(pub.id, sn)
    except Exception:  # noqa: BLE001 - an unstable Zenoh API: poses without source info
        return None


__all__ = ["FRAMES", "MocapSourceError", "RealMocapNode", "SourceOptions", "connect",
           "to_arena"]
