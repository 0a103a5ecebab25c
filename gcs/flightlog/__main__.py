"""``python -m gcs.flightlog summary RUN.mcap``: topics, counts, rates, time span.

Works on truncated files (it reads what is intact and says where it stopped).
"""

from __future__ import annotations

import argparse
import sys

from gcs.flightlog.reader import read_log


def summary(path: str) -> str:
    log = read_log(path)
    lines = [f"{path}: {log.size} bytes, {log.n_messages} messages, "
             f"{len(log.chunks)} chunks (largest {max((c[0] for c in log.chunks), default=0)}"
             f" B uncompressed)"]
    if log.complete:
        lines.append("closed cleanly")
    else:
        lines.append(f"TRUNCATED: read {log.bytes_ok} of {log.size} bytes ({log.error})")
    t0, t1 = log.first_log_time_ns, log.last_log_time_ns
    if t0 is not None:
        lines.append(f"sim time {t0 / 1e9:.3f} .. {t1 / 1e9:.3f} s "
                     f"(span {(t1 - t0) / 1e9:.3f} s)")
    run = log.metadata.get("run", {})
    if "start_wall_time_iso" in run:
        lines.append(f"run started {run['start_wall_time_iso']} (wall clock)")
    w = max([len(r["topic"]) for r in log.summary()] + [5])
    lines.append(f"{'topic':<{w}}  {'schema':<24} {'count':>7} {'rate Hz':>8} "
                 f"{'t0 s':>9} {'t1 s':>9}")
    for r in log.summary():
        lines.append(f"{r['topic']:<{w}}  {r['schema']:<24} {r['count']:>7} "
                     f"{r['rate_hz']:>8.2f} {r['t0']:>9.3f} {r['t1']:>9.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gcs.flightlog",
                                 description="Quick look at a learnfly MCAP run log.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("summary", help="topics, counts, rates and time span")
    s.add_argument("path")
    args = ap.parse_args(argv)
    if args.cmd == "summary":
        print(summary(args.path))
    return 0


if __name__ == "__main__":
    sys.exit(main())
