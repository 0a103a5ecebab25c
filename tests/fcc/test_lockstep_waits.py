"""The lockstep FCC's wait for a tick's inputs (``fcc.lockstep_shell.LockstepFcc.
_wait_inputs``): the cameras count as silent only while a tick waits for them. After a stall
of the whole arena (the GCS granted nothing for seconds, so there was no truth and no mocap
mark), the first tick must not give up on cameras that answer it: it once did ("no mocap
mark for 5 s ... going on without the cameras") and the FCU then failed safe and landed in
``tests/arena/test_kill.py``."""

import argparse
import threading
import time

from fcc.core import FccConfig, FccCore
from fcc.lockstep_shell import LockstepFcc
from learnfly import lockstep as ls


def _fcc() -> LockstepFcc:
    args = argparse.Namespace(secret=None, vehicle="antx")
    fcc = LockstepFcc(FccCore(FccConfig("antx", "antx")), args, threading.Event())
    fcc.gcs_released = True  # the grants are not what this test is about
    return fcc


def test_an_old_mark_after_an_arena_stall_does_not_release_the_cameras():
    fcc = _fcc()
    t = 7.304
    fcc.mocap_wall = time.monotonic() - 2 * ls.SILENT_WALL  # the last mark, before the stall

    def cameras_answer() -> None:
        time.sleep(0.3)
        with fcc._cond:
            fcc.mocap_t = t
            fcc.mocap_marks.append((t, 0))
            fcc.mocap_wall = time.monotonic()
            fcc._cond.notify_all()

    threading.Thread(target=cameras_answer, daemon=True).start()
    fcc._wait_inputs(t)
    assert not fcc.mocap_released


def test_cameras_silent_for_the_whole_wait_are_released():
    fcc = _fcc()
    fcc.mocap_wall = time.monotonic() - 2 * ls.SILENT_WALL
    t0 = time.monotonic()
    fcc._wait_inputs(1.0)  # nothing ever comes
    assert fcc.mocap_released
    assert time.monotonic() - t0 >= ls.SILENT_WALL - 0.01  # after a whole silent wait
