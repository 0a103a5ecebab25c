"""A trial the FCC flew on another controller than the mission's is invalid (an adaptive
controller that fell back to PX4 hold mid-trial must never be learnt from)."""

from pathlib import Path
from types import SimpleNamespace

from gcs.mission import load_mission
from gcs.runner import MissionRunner
from gcs.trial_health import assess

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


def _runner(flown: str) -> MissionRunner:
    mission = load_mission(MISSIONS / "eight_antx_silc_l1.yaml")
    link = SimpleNamespace(controller=lambda: flown, now=lambda: 0.0)
    return MissionRunner(mission, link, progress=lambda s: None)


def test_a_fallback_to_px4_invalidates_the_trial():
    healthy = assess(0.0, 10.0, 0.05, [k * 0.05 for k in range(201)],
                     [k * 0.01 for k in range(1001)], [(5.0, "OFFBOARD", True)])
    assert healthy.valid
    kept = _runner("l1")._controller_kept(healthy, 0.05)
    assert kept is healthy
    fell = _runner("px4")._controller_kept(healthy, 0.05)
    assert not fell.valid
    assert fell.reasons == ("the FCC fell back from l1 to px4 during the trial",)
    assert _runner("px4")._controller_kept(None, 0.05).reasons == fell.reasons


class _FailedSafeLink:
    """A narrow stand-in for an arena link whose FCU failed safe into AUTO_LAND mid-trial."""

    def __init__(self):
        self.t, self.air, self.arm, self.nav, self.sent = 0.0, True, True, "AUTO_LAND", []

    def now(self):
        return self.t

    def advance(self, dt):
        self.t += dt
        if self.nav == "AUTO_LAND" and self.t > 3.0:
            self.air, self.arm, self.nav = False, False, "AUTO_LOITER"  # landed, disarmed

    def command(self, cmd):
        self.sent.append(cmd.kind)
        if cmd.kind == "arm":
            self.arm = True
        if cmd.kind == "takeoff":
            self.air, self.nav = True, "AUTO_LOITER"

    def flying(self):
        return self.air

    def landed(self):
        return not self.air

    def armed(self):
        return self.arm

    def mode(self):
        return self.nav


def test_recover_lands_and_takes_off_again_after_a_failsafe():
    mission = load_mission(MISSIONS / "eight_antx_silc.yaml")
    link = _FailedSafeLink()
    MissionRunner(mission, link, progress=lambda s: None).recover()
    assert link.sent == ["land", "arm", "takeoff"]
    assert link.flying() and link.mode() == "AUTO_LOITER"
    hovering = _FailedSafeLink()
    hovering.nav = "OFFBOARD"
    MissionRunner(mission, hovering, progress=lambda s: None).recover()
    assert hovering.sent == []  # a hovering vehicle is left alone
