"""The mission runner: take off, (identify,) then fly the learning iterations of a mission
and learn between them (thesis §9.4, Algorithm 3; Fig. 8.3's serial arrangement: the
learnt set-points go to the stock controller).

The runner talks to the arena through a small :class:`ArenaLink` interface, so the same
code flies in-process (:class:`InProcessLink`, fast and deterministic, for tests) and
through the three processes over Zenoh (``gcs.process``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from gcs.learning import LiftedModel, e_pos
from gcs.links import InProcessLink
from gcs.mission import Mission
from gcs.trial_health import TrialHealth, assess
from gcs.trials import (
    InvalidTrialError,
    MissionAbortedError,
    RunResult,
    Trial,
    check_table,
    first_table,
    iteration_record,
    make_learner,
    n_samples,
    reference,
    thesis_model,
)
from learnfly import commands as cmds
from learnfly.px4 import NavState
from learnfly.records import IterationRecord

__all__ = ["ArenaLink", "InProcessLink", "InvalidTrialError", "MissionAbortedError",
           "MissionRunner", "NavState", "RunResult", "Trial", "check_table", "first_table",
           "iteration_record", "make_learner", "n_samples", "reference", "thesis_model"]


class ArenaLink(Protocol):
    """What the runner needs from the arena (sim time in seconds everywhere)."""

    def now(self) -> float: ...
    def command(self, cmd: cmds.Command) -> None: ...
    def advance(self, seconds: float) -> None: ...
    def frames_since(self, t0: float) -> tuple[np.ndarray, np.ndarray]: ...
    def flying(self) -> bool: ...
    def mode(self) -> str: ...
    def landed(self) -> bool: ...
    def armed(self) -> bool: ...


class MissionRunner:
    """Flies a :class:`Mission` through an :class:`ArenaLink`: the phases (take-off,
    settle, identify, trial, learn, land) and the one trial loop, :meth:`learn_trials`,
    that ``gcs fly`` and the transfer mission (:mod:`gcs.transfer_runner`) both fly."""

    LEAD = 0.5  # s between sending a table and its start

    def __init__(self, mission: Mission, link: ArenaLink,
                 progress: Callable[[str], None] = print,
                 on_trial: Callable[[Trial, RunResult], None] | None = None,
                 flightlog=None):
        self.m = mission
        self.link = link
        self.on_trial = on_trial
        self.flightlog = flightlog
        self._progress = progress

    def say(self, text: str) -> None:
        self._progress(text)
        if self.flightlog is not None and math.isfinite(self.link.now()):
            self.flightlog.event(self.link.now(), text.strip(), name="mission")

    # ---- phases ---------------------------------------------------------------------
    def take_off(self) -> None:
        link = self.link
        self.say(f"[{link.now():7.2f} s] arming, taking off to {self.m.takeoff_altitude:g} m")
        link.command(cmds.Arm())
        try:
            self._wait(link.armed, 5.0, "arming")
        except MissionAbortedError as exc:
            raise MissionAbortedError("the vehicle did not arm (see the FCU log: pre-arm "
                                      "checks)") from exc
        link.command(cmds.Takeoff(altitude=self.m.takeoff_altitude))
        self._wait(lambda: link.flying() and link.mode() == NavState.AUTO_LOITER.name, 30.0,
                   "take-off")

    def select_controller(self, name: str) -> None:
        """Select the FCC's position controller; refuse rather than fly stock PX4 silently."""
        try:
            self.link.command(cmds.SelectController(name=name))
        except Exception as exc:  # noqa: BLE001 - the FCC's refusal, whatever its type
            raise MissionAbortedError(f"the FCC refused controller {name!r}: {exc}") from exc
        if name == "px4":
            return
        got = getattr(self.link, "controller", None)
        if got is not None:
            try:
                self._wait(lambda: got() == name, 2.0, f"controller {name}")
            except MissionAbortedError as exc:
                raise MissionAbortedError(f"the FCC does not support controller {name!r} "
                                          f"(it flies {got()}): use controller: px4") from exc
        self.say(f"[{self.link.now():7.2f} s] position controller: {name}")

    def settle_at(self, point: np.ndarray) -> None:
        """Go to ``point`` and wait until the in-plane error stays below the tolerance for
        ``settle.hold`` seconds (Remark 54)."""
        link = self.link
        link.command(cmds.Goto(position=[float(v) for v in point], yaw=0.0))
        t_end = link.now() + self.m.settle_timeout
        good_since = math.inf
        while link.now() < t_end:
            link.advance(0.05)
            t, p = link.frames_since(link.now() - 0.5)
            if p.size == 0:
                good_since = math.inf  # no fresh mocap: not settled
                continue
            err = float(np.linalg.norm(p[-1, :2] - point[:2]))
            good_since = min(good_since, link.now()) if err < self.m.settle_tolerance \
                else math.inf
            if link.now() - good_since >= self.m.settle_hold:
                return
        raise MissionAbortedError(f"could not settle within {self.m.settle_tolerance * 100:.0f} cm "
                             f"of the start in {self.m.settle_timeout:g} s")

    def fly_trial(self, j: int, U: np.ndarray, model: LiftedModel) -> Trial:
        link = self.link
        t_ilc = model.t_ilc
        t_s = link.now() + self.LEAD
        link.command(cmds.Table(t_ilc=t_ilc, U=U, start=t_s,
                                hold_down=-self.m.trajectory.altitude, iteration=j))
        t_out = model.output_times(t_s)
        link.advance(t_out[-1] - link.now() + 0.1)
        t, p = link.frames_since(t_s - 0.1)
        waited = 0.0  # the last frames may still be on their way (camera latency, transport)
        while (t.size < 2 or t[-1] < t_out[-1]) and waited < self.FRAME_WAIT:
            link.advance(0.05)
            waited += 0.05
            t, p = link.frames_since(t_s - 0.1)
        if t.size < 2 or t[-1] < t_out[-1]:
            last = f"{t[-1]:.2f} s" if t.size else "none"
            raise MissionAbortedError(f"trial {j}: mocap frames missing (last at {last})")
        Y = np.column_stack([np.interp(t_out, t, p[:, a]) for a in (0, 1)])
        Y_d = reference(self.m, t_out, t_s)
        health = None
        data = getattr(link, "health_data", None)
        if data is not None:
            t_end = t_s + (len(U) - 1) * t_ilc  # the table's last sample
            health = assess(t_s, t_end, t_ilc, *data(t_s, t_end))
        health = self._controller_kept(health, t_ilc)
        return Trial(j, t_s, U.copy(), Y, Y_d, e_pos(Y, Y_d), health=health)

    def _controller_kept(self, health: TrialHealth | None, t_ilc: float) -> TrialHealth | None:
        """A trial the FCC flew on another position controller than the mission's (an
        adaptive controller that fell back to PX4 hold) is invalid: it is not a response of
        the loop the learning model describes."""
        got = getattr(self.link, "controller", None)
        if got is None or got() == self.m.controller:
            return health
        why = f"the FCC fell back from {self.m.controller} to {got()} during the trial"
        if health is None:
            return TrialHealth(math.nan, math.nan, None, 2 * t_ilc, (why,))
        return dataclasses.replace(health, reasons=(*health.reasons, why))

    MAX_REPEATS = 2  # an invalid trial is flown again at most this many times
    FRAME_WAIT = 1.0  # s of sim time to wait for the trial's last mocap frames

    def _fly_valid(self, j: int, U: np.ndarray, model: LiftedModel, label: str,
                   tags: dict) -> Trial:
        """Settle and fly trial ``j``; an invalid one (gaps, not in OFFBOARD) is reported,
        never learnt from, and flown again up to :attr:`MAX_REPEATS` times."""
        lp = self.m.learning
        for attempt in range(1 + self.MAX_REPEATS):
            if attempt:
                self.recover()
                self.between_trials()
                if self.m.controller != "px4":
                    self.select_controller(self.m.controller)  # after a fallback
            self.settle_at(self.m.trajectory.start)
            again = f" (repeat {attempt})" if attempt else ""
            self.say(f"[{self.link.now():7.2f} s] {label} j = {j}{again}: flying {len(U)} "
                     f"set-points at {1 / lp.t_ilc:g} Hz ({lp.algorithm})")
            self._log(IterationRecord(self.link.now(), j, "start", tags=tags))
            trial = self.fly_trial(j, U, model)
            if trial.health is None:
                return trial
            self.say(f"[{self.link.now():7.2f} s] {label} j = {j}: trial "
                     f"{trial.health.summary()}")
            if trial.health.valid:
                return trial
            self.say(f"          {label} j = {j}: e_pos {100 * trial.e_pos:.2f} cm of an "
                     "invalid trial: not learning from it")
        raise InvalidTrialError(f"{label} j = {j} invalid in {1 + self.MAX_REPEATS} tries "
                                f"({'; '.join(trial.health.reasons)}): the host cannot keep "
                                "the arena's streams (lower --speed)")

    def identify(self, n_samples: int):
        """Identification flight (§9.4.3): a multisine set-point table about the start on
        both axes (:func:`gcs.learning.excitation.multisine_table`), then a second-order
        model with delay fitted to the North axis (``gcs.learning.sysid``), used for both
        axes (G_x = G_y). Returns the lifted model and the identified model."""
        from gcs.learning import excitation
        from gcs.learning.sysid import identify

        link, t_ilc = self.link, self.m.learning.t_ilc
        start = self.m.trajectory.start
        self.settle_at(start)
        tk, U = excitation.multisine_table(start, t_ilc, self.m.seed + 99)
        self.say(f"[{link.now():7.2f} s] identification flight: {excitation.SECONDS:g} s of "
                 f"multisine set-points on {len(excitation.OMEGAS)} lines, 0.3-6.3 rad/s")
        t_s = link.now() + self.LEAD
        link.command(cmds.Table(t_ilc=t_ilc, U=U, start=t_s,
                                hold_down=-self.m.trajectory.altitude, iteration=-1))
        link.advance(t_s + tk[-1] + 0.2 - link.now())
        t, p = link.frames_since(t_s - 0.1)
        y = np.interp(t_s + tk, t, p[:, 0]) - start[0]
        model = identify(U[:, 0] - start[0], y, t_ilc, order=2, max_delay=15)
        self.say(f"          identified (North, fit {model.fit:.1f} %): {model.report()}")
        return model.lifted(n_samples, n_axes=2), model

    def _wait(self, predicate, timeout: float, what: str) -> None:
        t_end = self.link.now() + timeout
        while not predicate():
            if self.link.now() > t_end:
                raise MissionAbortedError(f"{what} did not complete in {timeout:g} s "
                                     f"(mode {self.link.mode()})")
            self.link.advance(0.1)

    def land(self) -> None:
        self.say(f"[{self.link.now():7.2f} s] landing")
        self.link.command(cmds.Land())
        self._wait(lambda: self.link.landed(), 30.0, "landing")
        self._wait(lambda: not self.link.armed(), 10.0, "auto-disarm")
        self.say(f"[{self.link.now():7.2f} s] landed and disarmed")

    def recover(self) -> None:
        """After an invalid trial the FCU may have failed safe (offboard lost: hold, then
        land). Bring the vehicle back to a hover (land, disarm, take off again if it is in a
        landing mode or on the ground) so that the trial can be flown again."""
        link = self.link
        if link.flying() and link.mode() in (NavState.OFFBOARD.name, NavState.AUTO_LOITER.name):
            return
        self.say(f"[{link.now():7.2f} s] the FCU failed safe ({link.mode()}): landing, then "
                 "taking off again")
        if link.flying():
            link.command(cmds.Land())
            self._wait(link.landed, 30.0, "landing")
        self._wait(lambda: not link.armed(), 15.0, "auto-disarm")
        self.take_off()

    def between_trials(self) -> None:
        """``between_iterations: land``: land, disarm, re-arm and take off again (the next
        trial settles first); ``hover``: nothing (the vehicle holds at the trial's end)."""
        if self.m.between == "land":
            self.land()
            self.take_off()

    # ---- the trial loop ---------------------------------------------------------------
    def learn_trials(self, U_first: np.ndarray, model: LiftedModel, n_trials: int, *,
                     label: str = "trial", stop_below: float | None = None,
                     final_update: bool = False, tags: dict | None = None) -> RunResult:
        """Settle, fly U_j, learn U_{j+1} (thesis Algorithm 3; the source and target phases
        of Algorithm 4): ``n_trials`` trials, or fewer once e_pos < ``stop_below``; the
        update after the last trial only if ``final_update``. Every trial's
        :class:`IterationRecord` (with ``tags``) goes to the log."""
        m, lp = self.m, self.m.learning
        learner = make_learner(m, model)
        result = RunResult(m.name, lp.algorithm, model, tags=dict(tags or {}))
        U = np.asarray(U_first, float)
        check_table(m, U)
        for j in range(n_trials):
            if j > 0:
                self.between_trials()
            trial = self._fly_valid(j, U, model, label, result.tags)
            result.trials.append(trial)
            e0 = result.trials[0].e_pos
            self.say(f"[{self.link.now():7.2f} s] {label} j = {j}: e_pos = "
                     f"{100 * trial.e_pos:.2f} cm ({100 * trial.e_pos / e0:.1f} % of j = 0)")
            done = stop_below is not None and trial.e_pos < stop_below
            last = j + 1 >= n_trials or done
            if learner is not None and (not last or final_update):
                w0 = time.perf_counter()
                U = np.asarray(learner.update(trial.U, trial.Y, trial.Y_d).U_next)
                trial.update_seconds = time.perf_counter() - w0
                check_table(m, U)
                self.say(f"          offline update ({lp.algorithm}) took "
                         f"{1000 * trial.update_seconds:.1f} ms")
            self._log(iteration_record(m, model, trial, U, self.link.now(), last,
                                       result.tags))
            if self.on_trial:
                self.on_trial(trial, result)
            if done:
                self.say(f"          e_pos < {100 * stop_below:g} cm: learnt")
                break
        result.U_next = U
        return result

    def _log(self, rec: IterationRecord) -> None:
        if self.flightlog is not None:
            self.flightlog.log_iteration(rec)

    # ---- the run --------------------------------------------------------------------
    def run(self, model: LiftedModel | None = None) -> RunResult:
        """``gcs fly``: take off, (identify,) the trials of the mission, land."""
        m, lp = self.m, self.m.learning
        N = n_samples(m)
        self.take_off()
        self.select_controller(m.controller)
        if model is None and lp.model == "identified":
            model, ident = self.identify(N)
            if self.flightlog is not None:
                self.flightlog.event(self.link.now(), f"identified model: {ident.report()}")
        model = model or thesis_model(m, N)
        U0 = first_table(m, model)  # U_0 = the reference
        result = self.learn_trials(U0, model, lp.iterations)
        self.land()
        return result
