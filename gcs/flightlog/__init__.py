"""The run's MCAP flight log: :class:`FlightLog` writes it, :func:`read_log` reads it back.

One file per run (``<run_dir>/run.mcap``), log time = sim time in ns, Foxglove well-known
schemas for poses / transforms / events and JSON channels for the rest, chunks ≤ 32 KiB
flushed every 0.2 s of sim time and at iteration boundaries (a ``kill -9`` loses ≤ 0.25 s).
See ``docs/flightlog.md``.
"""

from gcs.flightlog.reader import (
                                  LogData,
                                  LogError,
                                  TopicData,
                                  iteration_records,
                                  read_iterations,
                                  read_log,
                                  read_run_log,
)
from gcs.flightlog.writer import MAX_CHUNK, FlightLog

__all__ = ["MAX_CHUNK", "FlightLog", "LogData", "LogError", "TopicData", "iteration_records",
           "read_iterations", "read_log", "read_run_log"]
