"""learnfly.supervision: the orphan's exit decision, the parent watch, exit codes in words."""

import os
import subprocess
import sys

from learnfly.supervision import OrphanExit, ParentWatch, describe_exit


def test_orphan_exits_after_lingering_grounded_or_at_the_wall_bound():
    o = OrphanExit(max_wall=60.0, linger=2.0)
    assert not o.update(100.0, False)  # still flying: the FCC lands it
    assert not o.update(110.0, True)  # just touched down
    assert not o.update(111.0, False)  # bounced: the linger starts again
    assert not o.update(112.0, True) and not o.update(113.9, True)
    assert o.update(114.0, True)  # 2 s disarmed on the ground
    o = OrphanExit(max_wall=60.0)
    assert not o.update(0.0, None) and not o.update(59.9, None)
    assert o.update(60.0, None)  # nobody left to stop it


def test_parent_watch_sees_a_dead_parent():
    # outer python -> child python; the child reports whether its parent is gone, once
    # while the outer lives and once after it exited (its stdin pipe closes then)
    code = ("import os, sys, time; from learnfly.supervision import ParentWatch; "
            "w = ParentWatch(os.getppid()); print(w.direct, w.gone(), flush=True); "
            "sys.stdin.readline(); time.sleep(0.2); print(w.gone(), flush=True)")
    outer = subprocess.Popen(
        [sys.executable, "-c", "import subprocess, sys; subprocess.Popen([sys.executable, "
         f"'-c', {code!r}], stdin=subprocess.PIPE, stdout=sys.stdout); sys.stdin.readline()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=dict(os.environ))
    first = outer.stdout.readline().split()  # the outer is alive: it waits on its stdin
    outer.stdin.close()
    outer.wait()
    second = outer.stdout.readline().strip()
    assert first == ["True", "False"] and second == "True"
    assert not ParentWatch(os.getpid()).gone()


def test_exit_codes_in_words():
    assert describe_exit(-9) == "killed by SIGKILL"
    assert describe_exit(1) == "exited with code 1"
    assert describe_exit(None) == "still running"
