"""``python -m gcs.flightlog summary|check RUN.mcap``: a quick look at a run log.

``summary``: size, chunks, clean / truncated, sim-time span, every channel with its schema,
count and rate (the FCU telemetry channels marked), and the provenance record.
``check``: every JSON message against its channel's schema (exit 1 on a violation).
Both work on truncated files (they read what is intact and say "truncated at <time>");
a missing, empty, non-MCAP or foreign file is one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

from gcs.flightlog import schemas as sch
from gcs.flightlog.reader import LogData, LogError, read_run_log
from gcs.flightlog.validate import check_log

_TELEMETRY = re.compile(r"^/fcu/[^/]+/telemetry$")


def _provenance(log: LogData) -> list[str]:
    td = log.topics.get(sch.PROVENANCE_TOPIC)
    if td is None or not len(td):
        return ["provenance: none logged"]
    p: dict[str, Any] = td.messages[0]
    rev = p.get("git_revision") or "unknown (not a git checkout)"
    if p.get("git_dirty"):
        rev += " (with uncommitted changes)"
    lines = ["provenance:",
             f"  learnfly {p.get('project_version')}, git {rev}",
             f"  mission file {p.get('mission_file')}"]
    if p.get("run"):
        lines.append("  run " + ", ".join(f"{k} = {v}" for k, v in p["run"].items()))
    for name, v in sorted((p.get("vehicles") or {}).items()):
        files = ", ".join(f.get("path", "?") for f in v.get("files", []))
        lines.append(f"  vehicle {name}: profile {v.get('profile')}, files {files}, "
                     f"{len(v.get('px4_params', {}))} PX4 parameters")
    return lines


def summary(path: str) -> str:
    """The text ``summary`` prints."""
    log = read_run_log(path)
    lines = [f"{path}: {log.size} bytes, {log.n_messages} messages, "
             f"{len(log.chunks)} chunks (largest {max((c[0] for c in log.chunks), default=0)}"
             f" B uncompressed)"]
    if log.complete:
        lines.append("closed cleanly")
    else:
        lines.append(str(log.truncation()))
    for topic, n in sorted(log.undecodable.items()):
        lines.append(f"{topic}: {n} message(s) could not be decoded and were skipped")
    t0, t1 = log.first_log_time_ns, log.last_log_time_ns
    if t0 is not None:
        lines.append(f"sim time {t0 / 1e9:.3f} .. {t1 / 1e9:.3f} s "
                     f"(span {(t1 - t0) / 1e9:.3f} s)")
    run = log.metadata.get("run", {})
    if "start_wall_time_iso" in run:
        lines.append(f"run started {run['start_wall_time_iso']} (wall clock)")
    rows = log.summary()
    w = max([len(r["topic"]) for r in rows] + [5])
    lines.append(f"{'topic':<{w}}  {'schema':<24} {'count':>7} {'rate Hz':>8} "
                 f"{'t0 s':>9} {'t1 s':>9}")
    telemetry = []
    for r in rows:
        mark = ""
        if _TELEMETRY.match(r["topic"]):
            mark = "  <- FCU telemetry rate"
            telemetry.append(r)
        lines.append(f"{r['topic']:<{w}}  {r['schema']:<24} {r['count']:>7} "
                     f"{r['rate_hz']:>8.2f} {r['t0']:>9.3f} {r['t1']:>9.3f}{mark}")
    if not telemetry:
        lines.append("FCU telemetry: no /fcu/<veh>/telemetry channel in this log")
    for r in telemetry:
        lines.append(f"FCU telemetry {r['topic']}: {r['rate_hz']:.2f} Hz, {r['count']} "
                     f"messages")
    lines += _provenance(log)
    return "\n".join(lines)


def check(path: str) -> tuple[str, bool]:
    """The text ``check`` prints and whether every JSON message fits its schema."""
    log = read_run_log(path)
    bad = check_log(log)
    n = sum(len(td) for td in log.topics.values() if td.encoding == "json")
    lines = [f"{path}: {n} JSON messages on "
             f"{sum(td.encoding == 'json' for td in log.topics.values())} channels"]
    for topic, errs in bad.items():
        lines.append(f"{topic}: {len(errs)}{'+' if len(errs) >= 20 else ''} violation(s)")
        lines += [f"  {e}" for e in errs]
    lines.append("every message fits its schema" if not bad else "SCHEMA VIOLATIONS")
    return "\n".join(lines), not bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gcs.flightlog",
                                 description="Quick look at a learnfly MCAP run log.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("summary", help="channels, counts, rates, time span, provenance")
    s.add_argument("path")
    c = sub.add_parser("check", help="validate every JSON message against its schema")
    c.add_argument("path")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "summary":
            print(summary(args.path))
            return 0
        text, ok = check(args.path)
    except LogError as exc:
        print(f"python -m gcs.flightlog {args.cmd}: {exc}", file=sys.stderr)
        return 2
    print(text)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
