"""Source and (uncertain) target models of the transfer-map synthesis (thesis §10.3-10.4).

A :class:`Plant` is a SISO rational model with an optional dead time, ``G(s) = e^{-tau s}
num(s) / den(s)``; its frequency response is exact (the delay enters as ``e^{-j w tau}``).
For ``control.norm`` a Padé approximant of the delay is used (:meth:`Plant.tf`).

Uncertain targets are finite families of plants: uniform draws on a relative box (the
``ureal(..., 'Percentage', p)`` / ``usample`` reading of docs/reproduction.md, Ch. 9-10) plus,
optionally, the box corners (where the worst case of these problems lies).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np

__all__ = ["Plant", "second_order", "second_order_family", "coefficient_family", "responses"]


def _coeffs(name: str, c) -> tuple[float, ...]:
    a = np.atleast_1d(np.asarray(c, dtype=float))
    if a.ndim != 1 or a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"Plant.{name} = {c!r}: must be a non-empty finite 1-D sequence")
    a = np.trim_zeros(a, "f")  # leading zeros do not change the degree of the model
    return tuple(float(x) for x in a) or (0.0,)


@dataclass(frozen=True)
class Plant:
    """``G(s) = exp(-delay s) num(s) / den(s)``; coefficients highest power first."""

    num: tuple[float, ...]
    den: tuple[float, ...]
    delay: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "num", _coeffs("num", self.num))
        object.__setattr__(self, "den", _coeffs("den", self.den))
        if self.den == (0.0,):
            raise ValueError("Plant.den is zero")
        if len(self.num) > len(self.den):
            raise ValueError(f"Plant: improper, num degree {len(self.num) - 1} > den degree "
                             f"{len(self.den) - 1}")
        if not self.delay >= 0:
            raise ValueError(f"Plant.delay = {self.delay}, must be >= 0")

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        """Complex response ``G(j w)`` at the frequencies ``w`` [rad/s] (exact delay)."""
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(self.num, s) / np.polyval(self.den, s) * np.exp(-s * self.delay)

    def tf(self, pade_order: int = 8) -> control.TransferFunction:
        """Rational model; the delay (if any) as a Padé approximant of ``pade_order``."""
        G = control.tf(list(self.num), list(self.den))
        if self.delay > 0:
            G = G * control.tf(*control.pade(self.delay, pade_order))
        return G

    def dcgain(self) -> float:
        return self.num[-1] / self.den[-1]


def second_order(wn: float, xi: float) -> Plant:
    """``wn^2 / (s^2 + 2 xi wn s + wn^2)``, eq. (10.8)-(10.9)."""
    return Plant((wn**2,), (1.0, 2.0 * xi * wn, wn**2))


def _box(rng: np.random.Generator, n: int, dim: int, corners: bool) -> np.ndarray:
    """``n`` uniform points of [-1, 1]^dim, preceded by the 2^dim corners if asked."""
    pts = rng.uniform(-1.0, 1.0, (n, dim))
    if corners:
        pts = np.vstack([np.array(list(itertools.product((-1.0, 1.0), repeat=dim))), pts])
    return pts


def second_order_family(wn: float, xi: float, rel: float, n: int, seed: int = 0,
                        corners: bool = True) -> tuple[Plant, ...]:
    """Uniform ``wn (1 + rel a)``, ``xi (1 + rel b)``, ``a, b ~ U[-1, 1]`` (§10.3: rel = 0.2)."""
    pts = _box(np.random.default_rng(seed), n, 2, corners)
    return tuple(second_order(wn * (1 + rel * a), xi * (1 + rel * b)) for a, b in pts)


def coefficient_family(G: Plant, rel_num: float, rel_den: float, n: int, seed: int = 0,
                       corners: bool = True, monic: bool = True) -> tuple[Plant, ...]:
    """Independent uniform relative perturbations of the coefficients of ``G`` (§10.4.4).

    Every numerator coefficient varies by ``+-rel_num`` and every denominator coefficient by
    ``+-rel_den``, except the leading denominator coefficient when ``monic`` (it fixes the
    scale of the fraction).  Zero coefficients stay zero.  The delay is kept.
    """
    num, den = np.array(G.num), np.array(G.den)
    n_den = len(den) - (1 if monic else 0)
    pts = _box(np.random.default_rng(seed), n, len(num) + n_den, corners)
    out = []
    for p in pts:
        d = den.copy()
        d[len(den) - n_den:] *= 1 + rel_den * p[len(num):]
        out.append(Plant(tuple(num * (1 + rel_num * p[:len(num)])), tuple(d), G.delay))
    return tuple(out)


def responses(plants: Sequence[Plant], w: np.ndarray) -> np.ndarray:
    """Stacked ``G_k(j w)``, shape (len(plants), len(w))."""
    return np.stack([P.freqresp(w) for P in plants])
