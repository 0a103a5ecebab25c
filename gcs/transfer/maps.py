"""The frozen transfer map M(s) of eq. (10.10) (:class:`TransferMap`), its transfer function,
and the verified weighted norm ``||W (G_1 - G_2 M)||_inf`` of eq. (10.7)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import control
import numpy as np

from .plants import Plant
from .structure import MapStructure


@dataclass(frozen=True)
class TransferMap:
    """A transfer map M(s) and how well it matches (frozen value; arrays copied in).

    Attributes
    ----------
    num, den : coefficients of M, highest power first, constant terms 1 (eq. 10.10).
    structure : orders of numerator and denominator.
    norm : verified worst case ``max_k ||W (G_1 - G_2^(k) M)||_inf`` (``control.norm``).
    norm_grid : the same worst case on the (refined) frequency grid, exact delays.
    norm_minimax : the min-max value of the first stage on the grid (before the tie-break).
    mean_sq : mean over models and grid points in ``tiebreak_band`` of |e|^2 (the second
        stage's objective, reported also without it).
    worst_sample : index k of the worst family member.
    n_samples : K, size of the family the map was designed for.
    delays : how dead times were handled in ``norm`` (description).
    theta : the factor parameters (log-coefficients) found by the optimiser.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    structure: MapStructure
    norm: float
    norm_grid: float
    worst_sample: int
    n_samples: int
    norm_minimax: float = float("nan")
    mean_sq: float = float("nan")
    delays: str = "none"
    theta: tuple[float, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        for name in ("num", "den", "theta"):
            object.__setattr__(self, name, tuple(float(x) for x in getattr(self, name)))
        if len(self.num) != self.structure.n_num + 1 or len(self.den) != self.structure.n_den + 1:
            raise ValueError(f"TransferMap: num/den lengths {len(self.num)}/{len(self.den)} do "
                             f"not match {self.structure}")

    def tf(self) -> control.TransferFunction:
        return control.tf(list(self.num), list(self.den))

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    @property
    def zeros(self) -> np.ndarray:
        return np.roots(self.num)

    @property
    def poles(self) -> np.ndarray:
        return np.roots(self.den)

    @property
    def is_stable(self) -> bool:
        return bool(np.all(self.poles.real < 0))

    @property
    def is_minimum_phase(self) -> bool:
        return bool(np.all(self.zeros.real < 0))

    def __str__(self) -> str:
        def poly(c):
            n = len(c) - 1
            return " + ".join(f"{x:.3f}" + (f" s^{n - i}" if n - i > 1 else " s" if n - i else "")
                              for i, x in enumerate(c))
        return f"M(s) = ({poly(self.num)}) / ({poly(self.den)})"


def map_tf(M) -> control.TransferFunction:
    """A :class:`TransferMap`, a ``control`` TF or a ``(num, den)`` pair as a TF."""
    if isinstance(M, TransferMap):
        return M.tf()
    if isinstance(M, tuple) and len(M) == 2:
        return control.tf(list(M[0]), list(M[1]))
    if isinstance(M, control.TransferFunction):
        return M
    raise TypeError(f"transfer map must be a TransferMap, a TF or (num, den); got {type(M)}")


def weighted_norm(M, G1: Plant, targets: Sequence[Plant], W: control.TransferFunction,
                  pade_order: int = 8) -> np.ndarray:
    """``||W (G_1 - G_2^(k) M)||_inf`` for every k with ``control.norm`` (Padé delays)."""
    Mt = map_tf(M)
    G1t = G1.tf(pade_order)
    return np.array([float(control.norm(W * (G1t - G2.tf(pade_order) * Mt), "inf"))
                     for G2 in targets])


__all__ = ["TransferMap", "map_tf", "weighted_norm"]
