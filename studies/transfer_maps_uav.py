"""Transfer maps between the two drones of thesis §10.4.4, next to eqs. (10.14)-(10.15).

Models (set-point x_sp -> position x, identified; eqs. 10.12-10.13):
G_1 = e^{-0.25 s} (0.08 s + 1.94) / (s^2 + 1.75 s + 2.01) (ANT-X, source),
G_2 = e^{-0.20 s} (0.02 s + 1.97) / (s^2 + 1.92 s + 1.94) (ADAM-0, target).
Third-order numerator and denominator with unit constant terms, W = makeweight(40, 2, 0.99).
M_nom: nominal G_2; M_unc: uniform +-15 % on both numerator coefficients and +-10 % on the two
non-leading denominator coefficients of G_2 (16 corners + 100 uniform samples, seed 1).

Delays: exact ``e^{-j w tau}`` on the synthesis grid; Padé (order 8) in ``control.norm``.

Why the coefficients cannot be compared: with M(0) = 1 the weighted error at w = 0 is
``40 |G_1(0) - G_2(0)|`` whatever M is (2.012 for the nominal models; 13.29 at the worst
corner of the box), and with |W| falling from 40 the DC point is the peak: the min-max value
is pinned, and every map that keeps the rest of the frequency axis below it is optimal, the
thesis' maps included.  The table therefore also gives the worst case over
w in [0.1, 100] rad/s (where M can act) and the ``free_gain`` variant (M = K N/D, not the
thesis' structure) that removes the DC floor.

Run ``python -m studies.transfer_maps_uav``.
"""

from __future__ import annotations

import time

import numpy as np

from gcs.transfer import (
    MapStructure,
    Plant,
    SynthesisOptions,
    coefficient_family,
    makeweight,
    synthesize_map,
    weighted_norm,
)

G1 = Plant((0.08, 1.94), (1.0, 1.75, 2.01), 0.25)  # eq. (10.12)
G2 = Plant((0.02, 1.97), (1.0, 1.92, 1.94), 0.20)  # eq. (10.13)
W = makeweight(40.0, 2.0, 0.99)
M_1014 = ((0.14, 1.79, 1.79, 1.0), (0.15, 1.66, 1.78, 1.0))
M_1015 = ((0.50, 1.34, 1.60, 1.0), (0.49, 1.35, 1.50, 1.0))
BAND = (0.1, 100.0)


def band_worst(M, targets, band=BAND, n=2000) -> float:
    """max_k max_{w in band} |W (G_1 - G_2^(k) M)| on a log grid (exact delays)."""
    w = np.logspace(np.log10(band[0]), np.log10(band[1]), n)
    s = 1j * w
    Wn, Wd = (np.asarray(c, float).ravel() for c in (W.num[0][0], W.den[0][0]))
    Mj = np.polyval(M[0], s) / np.polyval(M[1], s)
    Wj = np.polyval(Wn, s) / np.polyval(Wd, s)
    return float(max(np.abs(Wj * (G1.freqresp(w) - G.freqresp(w) * Mj)).max() for G in targets))


def _fmt(c) -> str:
    return "[" + " ".join(f"{x:.3g}" for x in c) + "]"


def main() -> dict:
    fam = coefficient_family(G2, 0.15, 0.10, 100, seed=1)
    check = coefficient_family(G2, 0.15, 0.10, 300, seed=99)
    dc_floor = (40 * abs(G1.dcgain() - G2.dcgain()),
                max(40 * abs(G1.dcgain() - G.dcgain()) for G in fam))
    print(f"DC floor 40 |G1(0) - G2(0)|: nominal {dc_floor[0]:.4f}, worst of the uncertain set "
          f"{dc_floor[1]:.4f} (any M with M(0) = 1)\n")
    maps = {"eq. (10.14) M_nom": M_1014, "eq. (10.15) M_unc": M_1015}
    timing = {}
    for label, free, tb in (("", False, "none"), (" l2 tie-break", False, "l2"),
                            (" free gain", True, "none")):
        st, opt = MapStructure(3, 3, free_gain=free), SynthesisOptions(tiebreak=tb)
        for kind, targets in (("M_nom", [G2]), ("M_unc", fam)):
            t0 = time.perf_counter()
            M = synthesize_map(G1, targets, W, st, nominal=G2, options=opt)
            timing[f"{kind}{label}"] = time.perf_counter() - t0
            maps[f"ours {kind}{label}"] = (M.num, M.den)
    print("||W (G1 - G2 M)||_inf, worst case (control.norm, Padé 8); 'band': max over "
          f"w in {BAND} rad/s (exact delay)")
    print(f"{'map':28} {'nominal':>8} {'unc set':>8} {'check':>8} | {'band nom':>8} "
          f"{'band unc':>8} | num / den")
    out = {}
    for name, M in maps.items():
        nn = weighted_norm(M, G1, [G2], W)[0]
        nu = weighted_norm(M, G1, fam, W).max()
        nc = weighted_norm(M, G1, check, W).max()
        bn, bu = band_worst(M, [G2]), band_worst(M, fam)
        out[name] = {"num": list(M[0]), "den": list(M[1]), "nominal": nn, "unc": nu,
                     "check": nc, "band_nom": bn, "band_unc": bu}
        print(f"{name:28} {nn:8.4f} {nu:8.4f} {nc:8.4f} | {bn:8.4f} {bu:8.4f} | "
              f"{_fmt(M[0])} / {_fmt(M[1])}")
    print("\nsynthesis time [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in timing.items()))
    return out


if __name__ == "__main__":
    main()
