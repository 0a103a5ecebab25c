"""An orphaned ``gcs mocap`` (its gcs killed) must outlast the lockstep's release pause:
the truth stops by design while fcu-sim waits ``SILENT_WALL`` s for grants before it runs
free, and the FCC then waits for the cameras' marks. A mocap that took that pause for a
dead fcu-sim left the FCC without cameras and the vehicle to its vision-loss failsafe
(seen once in the suite under two CPU hogs: `test_kill_gcs_mid_flight_fcc_holds_then_lands`)."""

from __future__ import annotations

from gcs.mocap_process import TRUTH_SILENT_WALL, truth_silence_limit
from learnfly import lockstep as ls
from learnfly.supervision import OrphanExit


def test_lockstep_orphan_mocap_outlasts_the_release_pause():
    # the mocap exits once the truth has been silent for the limit plus OrphanExit.linger;
    # fcu-sim runs free SILENT_WALL s after the last grant: keep 3 s of wall for it to resume
    exit_after = truth_silence_limit(lockstep=True) + OrphanExit.linger
    assert exit_after - ls.SILENT_WALL >= 3.0


def test_free_running_orphan_mocap_keeps_its_limit():
    assert truth_silence_limit(lockstep=False) == TRUTH_SILENT_WALL
