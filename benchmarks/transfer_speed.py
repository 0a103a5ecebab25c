"""Synthesis time of a third-order transfer map with 100 uncertainty samples (goal <= 10 s).

Cases: the §10.4.4 uncertain UAV problem (eq. 10.13 with +-15 %/+-10 % on its coefficients,
16 corners + 100 samples, delays) and the §10.3 problem (+-20 % on w_T, xi_T, 4 corners +
100 samples) with a third-order map instead of eq. (10.10); default options (6 starts).
Median of ``--repeats`` runs, printed as JSON.

    python benchmarks/transfer_speed.py
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs.transfer import (  # noqa: E402
    MapStructure,
    Plant,
    coefficient_family,
    makeweight,
    second_order,
    second_order_family,
    synthesize_map,
)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    W = makeweight(40.0, 2.0, 0.99)
    G1u = Plant((0.08, 1.94), (1.0, 1.75, 2.01), 0.25)
    G2u = Plant((0.02, 1.97), (1.0, 1.92, 1.94), 0.20)
    cases = {
        "uav_unc_3x3": (G1u, coefficient_family(G2u, 0.15, 0.10, 100, seed=1), G2u),
        "msd_20pct_3x3": (second_order(4.0, 0.7), second_order_family(1.0, 0.8, 0.2, 100, seed=1),
                          second_order(1.0, 0.8)),
    }
    out = {}
    for name, (G1, fam, nom) in cases.items():
        times, M = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            M = synthesize_map(G1, fam, W, MapStructure(3, 3), nominal=nom)
            times.append(time.perf_counter() - t0)
        out[name] = {"models": len(fam), "median_s": statistics.median(times),
                     "min_s": min(times), "max_s": max(times), "norm": M.norm,
                     "norm_grid": M.norm_grid, "goal_s": 10.0,
                     "meets_goal": statistics.median(times) <= 10.0}
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
