"""Fixed structure of the transfer map, stable and minimum phase by construction (eq. 10.10).

The map is biproper or strictly proper with both polynomials normalised to a unit constant
term (eq. 10.10, and the third-order maps eq. 10.14-10.15)::

    M(s) = (a_1 s^n + ... + a_n s + 1) / (b_1 s^m + ... + b_m s + 1).

Each polynomial is parametrised as a product of factors with positive coefficients,

    p(s) = prod_i (alpha_i s^2 + beta_i s + 1) * (tau s + 1)^(n mod 2),
    alpha_i = e^{theta}, beta_i = e^{theta'}, tau = e^{theta''},

so every parameter vector gives a Hurwitz polynomial (a quadratic with positive coefficients
has its roots in the open left half plane), and every Hurwitz polynomial of exact degree n
with p(0) = 1 is reached (its real roots pair into quadratics, an odd degree leaves one real
root for the linear factor).  Hence M is stable and minimum phase for every theta: the
optimisation needs no stability constraint.  The map is smooth in theta, so gradients are
exact: d log p / d theta = (d factor / d theta) / factor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MapStructure", "factor_params", "poly_from_factors"]


def _n_factor_params(n: int) -> int:
    return n  # 2 per quadratic, 1 for the linear factor


def poly_from_factors(theta: np.ndarray, n: int) -> np.ndarray:
    """Coefficients (highest first, constant 1) of the Hurwitz polynomial of ``theta``."""
    theta = np.asarray(theta, dtype=float)
    p = np.array([1.0])
    for i in range(n // 2):
        p = np.polymul(p, [np.exp(theta[2 * i]), np.exp(theta[2 * i + 1]), 1.0])
    if n % 2:
        p = np.polymul(p, [np.exp(theta[n - 1]), 1.0])
    return p


def factor_params(poly, n: int, mirror: bool = False) -> np.ndarray:
    """Inverse of :func:`poly_from_factors`: log-coefficients of the factors of ``poly``.

    ``poly`` (highest first) is scaled to a unit constant term.  With ``mirror`` roots in the
    closed right half plane are reflected (and roots at 0 moved to -1e-3) first, which turns
    any polynomial into a Hurwitz starting point; otherwise they raise ``ValueError``.
    """
    c = np.trim_zeros(np.asarray(poly, dtype=float), "f")
    if len(c) - 1 != n:
        raise ValueError(f"polynomial {c.tolist()} has degree {len(c) - 1}, expected {n}")
    if n == 0:
        return np.zeros(0)
    r = np.roots(c)
    if np.any(r.real >= 0):
        if not mirror:
            raise ValueError(f"polynomial {c.tolist()} is not Hurwitz (roots {r})")
        r = np.where(np.abs(r) < 1e-3, -1e-3, -np.abs(r.real) + 1j * r.imag)
    real = sorted(x.real for x in r if abs(x.imag) <= 1e-12 * max(1.0, abs(x)))
    cplx = [x for x in r if x.imag > 1e-12 * max(1.0, abs(x))]
    theta = []
    for x in cplx:  # (s - x)(s - conj x) / |x|^2
        theta += [np.log(1.0 / abs(x) ** 2), np.log(-2.0 * x.real / abs(x) ** 2)]
    linear = real.pop() if n % 2 else None  # the slowest real root (closest to 0)
    for a, b in zip(real[0::2], real[1::2], strict=True):  # (s/|a| + 1)(s/|b| + 1)
        ta, tb = -1.0 / a, -1.0 / b
        theta += [np.log(ta * tb), np.log(ta + tb)]
    if linear is not None:
        theta.append(np.log(-1.0 / linear))
    return np.array(theta)


@dataclass(frozen=True)
class MapStructure:
    """Orders of the map: numerator degree ``n_num``, denominator degree ``n_den``.

    eq. (10.10) is ``MapStructure(2, 2)``; eq. (10.14)-(10.15) are ``MapStructure(3, 3)``.
    ``theta`` stacks the numerator then the denominator factor parameters.  With
    ``free_gain`` (not the thesis' structure) the map is ``K N(s) / D(s)``, ``K = e^{theta_K}``
    > 0 last in ``theta``, so that M(0) can differ from 1.
    """

    n_num: int
    n_den: int
    free_gain: bool = False

    def __post_init__(self) -> None:
        if not (0 <= self.n_num <= self.n_den):
            raise ValueError(f"MapStructure({self.n_num}, {self.n_den}): need "
                             "0 <= n_num <= n_den (a proper map)")

    @property
    def n_params(self) -> int:
        return (_n_factor_params(self.n_num) + _n_factor_params(self.n_den)
                + int(self.free_gain))

    def split(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.n_params,):
            raise ValueError(f"theta has shape {theta.shape}; expected ({self.n_params},)")
        return theta[:self.n_num], theta[self.n_num:self.n_num + self.n_den]

    def gain(self, theta: np.ndarray) -> float:
        """K (1 unless ``free_gain``)."""
        return float(np.exp(theta[-1])) if self.free_gain else 1.0

    def polys(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) coefficients, highest power first (den constant 1)."""
        tn, td = self.split(theta)
        return (self.gain(theta) * poly_from_factors(tn, self.n_num),
                poly_from_factors(td, self.n_den))

    def params(self, num, den, mirror: bool = False) -> np.ndarray:
        """theta of a map given by its polynomials (scaled to unit constant terms).

        Without ``free_gain`` the DC gain ``num[-1] / den[-1]`` is dropped (set to 1).
        """
        num = np.asarray(num, dtype=float)
        den = np.asarray(den, dtype=float)
        theta = [factor_params(num / num[-1], self.n_num, mirror),
                 factor_params(den / den[-1], self.n_den, mirror)]
        if self.free_gain:
            K = num[-1] / den[-1]
            if not K > 0:
                if not mirror:
                    raise ValueError(f"DC gain {K} of the map must be > 0")
                K = abs(K) or 1.0
            theta.append([np.log(K)])
        return np.concatenate(theta)

    def response(self, theta: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``M(s)`` and ``d M / d theta`` (shape (n_params, len(s))) at complex points ``s``."""
        tn, td = self.split(theta)
        s = np.asarray(s, dtype=complex)
        dlog = np.empty((self.n_params, s.size), dtype=complex)
        M = np.ones(s.size, dtype=complex)
        for sign, th, n, off in ((1.0, tn, self.n_num, 0), (-1.0, td, self.n_den, self.n_num)):
            val = np.ones(s.size, dtype=complex)
            for i in range(n // 2):
                a, b = np.exp(th[2 * i]), np.exp(th[2 * i + 1])
                f = a * s**2 + b * s + 1.0
                val *= f
                dlog[off + 2 * i] = sign * a * s**2 / f
                dlog[off + 2 * i + 1] = sign * b * s / f
            if n % 2:
                tau = np.exp(th[n - 1])
                f = tau * s + 1.0
                val *= f
                dlog[off + n - 1] = sign * tau * s / f
            M = M * val if sign > 0 else M / val
        if self.free_gain:
            M = M * self.gain(theta)
            dlog[-1] = 1.0
        return M, M * dlog
