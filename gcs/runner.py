"""The mission runner: take off, (identify,) then fly the learning iterations of a mission
and learn between them (thesis §9.4, Algorithm 3; Fig. 8.3's serial arrangement: the
learnt set-points go to the stock controller).

The runner talks to the arena through a small :class:`ArenaLink` interface, so the same
code flies in-process (:class:`InProcessLink`, fast and deterministic, for tests) and
through the three processes over Zenoh (``gcs.process``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import control
import numpy as np

from gcs.learning import LiftedModel, e_pos, lift_continuous
from gcs.learning.factory import build_learner
from gcs.mission import Mission
from learnfly import commands as cmds
from learnfly.px4 import LandedState, NavState
from learnfly.vehicle import load_description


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


class MissionAbortedError(RuntimeError):
    """The mission stopped before its end (the reason says why); the log is kept."""


@dataclass
class Trial:
    j: int
    t_start: float
    U: np.ndarray  # (N, 2) applied set-points, north/east
    Y: np.ndarray  # (N, 2) measured at the output times
    Y_d: np.ndarray  # (N, 2)
    e_pos: float
    update_seconds: float = math.nan


@dataclass
class RunResult:
    mission: str
    algorithm: str
    model: LiftedModel
    trials: list[Trial] = field(default_factory=list)

    @property
    def e_pos(self) -> list[float]:
        return [t.e_pos for t in self.trials]


def thesis_model(mission: Mission, n_samples: int) -> LiftedModel:
    """Lift the vehicle's identified closed loop (eqs. 9.12 / 10.13) at t_ILC, both axes."""
    v = load_description(mission.vehicle, mission.profile)
    tg = v.targets
    if not tg.position_num:
        raise MissionAbortedError(f"vehicle {v.name} ({v.profile}) has no position-loop model; "
                             "use learning.model.source: identified")
    sys = control.tf(list(tg.position_num), list(tg.position_den))
    return lift_continuous(sys, mission.learning.t_ilc, n_samples, delay=tg.position_delay,
                           n_axes=2)


def learning_params(mission: Mission) -> dict:
    lp = mission.learning
    return {"P0": lp.P0, "R": lp.R, "Q": lp.Q, "W_e": lp.W_e, "W_du": lp.W_du, "W_u": lp.W_u,
            "accel_max": lp.accel_max}


def make_learner(mission: Mission, model: LiftedModel):
    return build_learner(mission.learning.algorithm, model, learning_params(mission))


class MissionRunner:
    """Flies a :class:`Mission` through an :class:`ArenaLink`."""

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
        self._wait(lambda: link.flying() and link.mode() == "AUTO_LOITER", 30.0, "take-off")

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
        if t.size < 2 or t[-1] < t_out[-1]:
            raise MissionAbortedError(f"trial {j}: mocap frames missing (last at {t[-1]:.2f} s)")
        Y = np.column_stack([np.interp(t_out, t, p[:, a]) for a in (0, 1)])
        Y_d = self.m.trajectory.position(t_out - t_s)[:, :2]
        return Trial(j, t_s, U.copy(), Y, Y_d, e_pos(Y, Y_d))

    IDENT_SECONDS = 40.0  # length of the identification excitation
    IDENT_OMEGAS = (0.3, 0.6, 1.0, 1.5, 2.2, 3.1, 4.5, 6.3)  # rad/s, the eight's band
    IDENT_AMPLITUDE = 0.12  # m per line and axis

    def identify(self, n_samples: int):
        """Identification flight (§9.4.3): a multisine set-point table about the start on
        both axes, then a second-order model with delay fitted to the North axis
        (``gcs.learning.sysid``), used for both axes (G_x = G_y). Returns the lifted model
        and the identified model."""
        from gcs.learning.sysid import identify

        link, t_ilc = self.link, self.m.learning.t_ilc
        start = self.m.trajectory.start
        self.settle_at(start)
        n = int(self.IDENT_SECONDS / t_ilc)
        tk = np.arange(n) * t_ilc
        rng = np.random.default_rng(self.m.seed + 99)
        ex = np.zeros((n, 2))
        for a in range(2):
            for w in self.IDENT_OMEGAS:
                ex[:, a] += self.IDENT_AMPLITUDE * np.sin(w * tk + rng.uniform(0, 2 * np.pi))
        ramp = np.clip(tk / 2.0, 0.0, 1.0) * np.clip((tk[-1] - tk) / 2.0, 0.0, 1.0)
        U = start[:2] + ex * ramp[:, None]
        self.say(f"[{link.now():7.2f} s] identification flight: {self.IDENT_SECONDS:g} s of "
                 f"multisine set-points on {len(self.IDENT_OMEGAS)} lines, 0.3-6.3 rad/s")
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

    # ---- the run --------------------------------------------------------------------
    def run(self, model: LiftedModel | None = None) -> RunResult:
        m, lp = self.m, self.m.learning
        N = int(round(m.trajectory.duration / lp.t_ilc)) + 1
        self.take_off()
        if m.controller != "px4":
            self.say(f"[{self.link.now():7.2f} s] position controller: {m.controller}")
        self.link.command(cmds.SelectController(name=m.controller))
        if model is None and lp.model == "identified":
            model, ident = self.identify(N)
            if self.flightlog is not None:
                self.flightlog.event(self.link.now(), f"identified model: {ident.report()}")
        model = model or thesis_model(m, N)
        learner = make_learner(m, model)
        result = RunResult(m.name, lp.algorithm, model)
        U = m.trajectory.position(model.input_times())[:, :2]  # U_0 = the reference
        start = m.trajectory.start
        for j in range(lp.iterations):
            self.settle_at(start)
            self.say(f"[{self.link.now():7.2f} s] trial j = {j}: flying {N} set-points at "
                     f"{1 / lp.t_ilc:g} Hz ({lp.algorithm})")
            if self.flightlog is not None:
                self.flightlog.mark_iteration(self.link.now(), j, "start")
            trial = self.fly_trial(j, U, model)
            result.trials.append(trial)
            e0 = result.trials[0].e_pos
            self.say(f"[{self.link.now():7.2f} s] trial j = {j}: e_pos = {100 * trial.e_pos:.2f}"
                     f" cm ({100 * trial.e_pos / e0:.1f} % of j = 0)")
            if learner is not None and j + 1 < lp.iterations:
                w0 = time.perf_counter()
                step = learner.update(trial.U, trial.Y, trial.Y_d)
                trial.update_seconds = time.perf_counter() - w0
                U = np.asarray(step.U_next)
                self._check_table(U)
                self.say(f"          offline update ({lp.algorithm}) took "
                         f"{1000 * trial.update_seconds:.1f} ms")
            if self.flightlog is not None:
                self.flightlog.mark_iteration(self.link.now(), j, "stop",
                                              **learning_record(m, model, trial, U))
            if self.on_trial:
                self.on_trial(trial, result)
        self.land()
        return result

    def _check_table(self, U: np.ndarray) -> None:
        """Learnt set-points must stay inside the arena. (They may move faster than the
        vehicle: in the serial arrangement they are set-points, not a path to fly.)"""
        p = np.column_stack([U, np.full(len(U), -self.m.trajectory.altitude)])
        for q in p:
            if not np.all(np.isfinite(q)) or not self.m.arena.contains(q, 0.0):
                raise MissionAbortedError(f"the learnt set-points leave the arena at "
                                          f"{np.round(q, 2).tolist()}: not flying them")

    def land(self) -> None:
        self.say(f"[{self.link.now():7.2f} s] landing")
        self.link.command(cmds.Land())
        self._wait(lambda: self.link.landed(), 30.0, "landing")
        self._wait(lambda: not self.link.armed(), 10.0, "auto-disarm")
        self.say(f"[{self.link.now():7.2f} s] landed and disarmed")


def learning_record(m: Mission, model: LiftedModel, trial: Trial, U_next: np.ndarray) -> dict:
    """Everything ``gcs learn`` needs to redo the update from the log (principle 5)."""
    lp = m.learning
    return {
        "mission": m.name, "algorithm": lp.algorithm, "t_ilc": model.t_ilc,
        "shift": model.shift, "delay_steps": model.delay_steps,
        "markov": model.markov.tolist(),
        "params": learning_params(m),
        "t_start": trial.t_start, "U_j": trial.U.tolist(), "Y_j": trial.Y.tolist(),
        "Y_d": trial.Y_d.tolist(), "e_pos": trial.e_pos,
        "U_next": np.asarray(U_next).tolist(),
        "update_seconds": None if math.isnan(trial.update_seconds) else trial.update_seconds,
        "last": bool(trial.j + 1 >= lp.iterations),
    }


class InProcessLink:
    """:class:`ArenaLink` over :class:`gcs.inprocess.InProcessArena`."""

    def __init__(self, arena):
        self.arena = arena

    def now(self) -> float:
        return self.arena.sim.t

    def command(self, cmd: cmds.Command) -> None:
        self.arena.command(cmd)

    def advance(self, seconds: float) -> None:
        if seconds > 0:
            self.arena.run(seconds)

    def frames_since(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        frames = self.arena.frames
        k = len(frames)
        while k > 0 and frames[k - 1].capture_time >= t0:
            k -= 1
        sel = frames[k:]
        return (np.array([f.capture_time for f in sel]),
                np.array([f.position for f in sel]).reshape(-1, 3))

    def flying(self) -> bool:
        return self.arena.sim.landed_state == LandedState.IN_AIR

    def mode(self) -> str:
        return self.arena.sim.nav_state.name

    def landed(self) -> bool:
        return self.arena.sim.landed_state == LandedState.ON_GROUND

    def armed(self) -> bool:
        return self.arena.sim.armed


__all__ = ["ArenaLink", "InProcessLink", "MissionAbortedError", "MissionRunner", "NavState",
           "RunResult", "Trial", "make_learner", "thesis_model"]
