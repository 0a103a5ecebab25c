"""The run log's learning and scene records: the ``/iteration`` markers, the trials' paths
and the arena on ``/scene/*`` and the run's ``/provenance`` (a part of
:class:`gcs.flightlog.writer.FlightLog`, which inherits these methods)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from foxglove import channels as fch

from gcs.flightlog import scene
from gcs.flightlog import schemas as sch
from learnfly.records import IterationRecord


class RecordTopics:
    """``log_iteration``, ``mark_iteration``, ``log_arena``, ``log_scene`` and
    ``log_provenance`` of :class:`~gcs.flightlog.writer.FlightLog` (they use its
    ``_guard``, ``_t_ns``, ``_write``, ``_log_json``, ``_channel`` and ``flush``)."""

    _down: float  # m NED: the newest set-point's altitude (FlightLog.log_setpoint)

    def log_iteration(self, rec: IterationRecord) -> bool:
        """The ``/iteration`` record of a trial (:class:`learnfly.records.IterationRecord`),
        then flush."""
        d = rec.to_dict()
        t, j, phase = d.pop("t"), d.pop("j"), d.pop("phase")
        ok = self.mark_iteration(t, j, phase, **d)
        if phase == "stop" and d.get("Y_j") is not None and d.get("Y_d") is not None:
            tag = "/".join(str(d[k]) for k in ("case", "vehicle") if d.get(k))
            self.log_scene(scene.PATHS_TOPIC, t, lambda t_ns: scene.paths_update(
                t_ns, j, d["Y_d"], d["Y_j"], self._down, tag))
        return ok

    def log_arena(self, t: float, name: str, north: Sequence[float], east: Sequence[float],
                  down: Sequence[float]) -> bool:
        """The arena's flight volume on ``/scene/arena`` (foxglove.SceneUpdate, once)."""
        return self.log_scene(scene.ARENA_TOPIC, t, lambda t_ns: scene.arena_update(
            t_ns, name, north, east, down))

    def log_scene(self, topic: str, t: float, build: Callable[[int], Any]) -> bool:
        """A ``foxglove.SceneUpdate`` ``build(t_ns)`` on ``topic`` (:mod:`.scene`)."""
        def go() -> None:
            t_ns = self._t_ns(t)
            msg = build(t_ns)
            self._write(topic, t_ns, self._channel(topic, fch.SceneUpdateChannel), msg, 4096)

        return self._guard(topic, go)

    def log_provenance(self, t: float, data: Mapping[str, Any]) -> bool:
        """What the run was made of: ``/provenance`` (JSON; mission and vehicle files, PX4
        parameters, project version, git revision), written once at the start."""
        topic = sch.PROVENANCE_TOPIC
        return self._guard(topic, lambda: self._log_json(
            topic, sch.PROVENANCE, self._t_ns(t), {"t": float(t), **data}))

    def mark_iteration(self, t: float, j: int, phase: str, **data: Any) -> bool:
        """Iteration marker ``/iteration`` (JSON), then flush.

        ``phase`` is ``"start"`` or ``"stop"``; ``data`` holds what ``gcs learn`` needs to
        redo the update from the log alone (``Y_d``, ``U_j``, ``t_ilc``, ``model``, ...;
        numpy arrays are written as nested lists).
        """
        if phase not in ("start", "stop"):
            raise ValueError(f"FlightLog.mark_iteration: phase = {phase!r}, must be "
                             f"'start' or 'stop'")
        topic = sch.ITERATION_TOPIC

        def go() -> None:
            t_ns = self._t_ns(t)
            self._log_json(topic, sch.ITERATION, t_ns,
                           {"t": float(t), "j": int(j), "phase": phase, **data})
            self.flush()

        ok = self._guard(topic, go)
        if not ok:
            self.flush()
        return ok
