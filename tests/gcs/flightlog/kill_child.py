"""Child process of the kill -9 test: logs the synthetic run until killed.

``python tests/gcs/flightlog/kill_child.py RUN_DIR SPEED`` writes ``RUN_DIR/run.mcap`` at
``SPEED`` x real time and, after each truth sample, prints the sim time (s) of the newest
message it has handed to the writer, unbuffered. The parent kills it with SIGKILL, or
stops it with SIGTERM, which this shell turns into a clean close (the pattern a process
using FlightLog follows).
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

from gcs.flightlog import FlightLog  # noqa: E402
from tests.gcs.flightlog.synth import calls  # noqa: E402


def main() -> None:
    run_dir, speed = sys.argv[1], float(sys.argv[2])
    log = FlightLog(run_dir).open()

    def on_term(signum: int, frame: object) -> None:
        log.close()
        sys.exit(0)

    signal.signal(signal.SIGTERM, on_term)
    wall0 = time.monotonic()
    print("open", flush=True)
    for name, args, kw in calls(duration=60.0, seed=1):
        getattr(log, name)(*args, **kw)
        if name == "log_truth":
            t = args[1]
            ahead = t / speed - (time.monotonic() - wall0)
            if ahead > 0:
                time.sleep(ahead)
            print(f"{log.last_t_ns / 1e9:.9f}", flush=True)
    log.close()


if __name__ == "__main__":
    main()
