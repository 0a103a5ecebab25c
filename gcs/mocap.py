"""Motion-capture emulator: what the arena's OptiTrack cameras report (thesis Appendix A).

A clock-free core. The GCS shell feeds it each vehicle's world truth as it arrives
(``on_truth``, 240 Hz or more) and asks at any sim time for the frames due
(``poll(t)``). Frames are captured on the camera clock (``rate_hz``, 30-240 Hz), with the
pose interpolated to the capture instant, white position and attitude noise, random and
scheduled dropouts (occlusions), and published ``latency`` after capture, with the
capture time in the frame.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from gcs.arena import MocapConfig
from learnfly.geometry import quat_multiply


@dataclass(frozen=True)
class TruthSample:
    t: float
    position: np.ndarray  # NED m
    quaternion: np.ndarray  # [w, x, y, z] body FRD -> NED


@dataclass(frozen=True)
class MocapPose:
    """One rigid-body frame: ``learnfly/mocap/<body>/pose``."""

    body: str
    capture_time: float  # s, sim time of the exposure
    position: np.ndarray  # NED m
    quaternion: np.ndarray  # [w, x, y, z]
    tracking_valid: bool


def _interpolate(a: TruthSample, b: TruthSample, t: float) -> tuple[np.ndarray, np.ndarray]:
    if b.t <= a.t:
        return b.position, b.quaternion
    w = min(max((t - a.t) / (b.t - a.t), 0.0), 1.0)
    qb = b.quaternion if float(a.quaternion @ b.quaternion) >= 0 else -b.quaternion
    q = (1 - w) * a.quaternion + w * qb  # nlerp: exact enough between 240 Hz samples
    return (1 - w) * a.position + w * b.position, q / np.linalg.norm(q)


class MocapEmulator:
    """``on_truth(body, sample)`` then ``poll(t) -> [MocapPose]`` (see module docstring)."""

    def __init__(self, config: MocapConfig, bodies: list[str], seed: int = 0):
        self.config = config
        self.bodies = list(bodies)
        self.rng = np.random.default_rng(seed)
        self.period = 1.0 / config.rate_hz
        self._frame = 0  # index of the next frame to capture
        self._history: dict[str, deque[TruthSample]] = {b: deque(maxlen=64) for b in bodies}
        self._outbox: deque[tuple[float, MocapPose]] = deque()
        self.frames_captured = 0
        self.frames_dropped = 0

    def on_truth(self, body: str, sample: TruthSample) -> None:
        if body in self._history:
            self._history[body].append(sample)

    def occluded(self, body: str, t: float) -> bool:
        return any(o.body == body and o.start <= t < o.start + o.duration
                   for o in self.config.occlusions)

    def poll(self, t: float) -> list[MocapPose]:
        """Capture every frame whose exposure time has passed; return those due by ``t``."""
        while (self._frame * self.period) <= t - self.config.latency + 1e-12:
            self._capture(self._frame * self.period)
            self._frame += 1
        out = []
        while self._outbox and self._outbox[0][0] <= t + 1e-12:
            out.append(self._outbox.popleft()[1])
        return out

    def _capture(self, tc: float) -> None:
        cfg = self.config
        for body, hist in self._history.items():
            pose = self._pose_at(hist, tc)
            if pose is None:
                continue  # nothing seen yet
            lost = self.occluded(body, tc) or self.rng.random() < cfg.dropout_probability
            self.frames_captured += 1
            if lost:
                self.frames_dropped += 1
                continue  # an occluded body is simply not in the frame (Motive drops it)
            position, q = pose
            noise = self.rng.standard_normal(6)
            position = position + cfg.position_std * noise[:3]
            dtheta = cfg.attitude_std * noise[3:]
            angle = float(np.linalg.norm(dtheta))
            if angle > 0:
                axis = dtheta / angle
                dq = np.array([math.cos(angle / 2), *(axis * math.sin(angle / 2))])
                q = quat_multiply(q, dq)
            frame = MocapPose(body, tc, position, q, True)
            self._outbox.append((tc + cfg.latency, frame))

    @staticmethod
    def _pose_at(hist: deque[TruthSample], tc: float) -> tuple[np.ndarray, np.ndarray] | None:
        if not hist:
            return None
        if tc <= hist[0].t:
            return hist[0].position, hist[0].quaternion
        prev = hist[0]
        for sample in hist:
            if sample.t >= tc:
                return _interpolate(prev, sample, tc)
            prev = sample
        return hist[-1].position, hist[-1].quaternion  # truth late: hold the newest
