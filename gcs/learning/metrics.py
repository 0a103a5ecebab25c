"""Learning metrics: ||E_j||_2 (Tables 9.2-9.3), e_pos (eq. 9.11), Table 9.4 indicators."""

from __future__ import annotations

import numpy as np

from learnfly.metrics import e_pos

__all__ = ["error_norm", "e_pos", "relative_indicators", "steady_state"]


def error_norm(Y_d: np.ndarray, Y_j: np.ndarray) -> float:
    """``||E_j||_2`` with ``E_j = Y_d - Y_j`` over all samples (and axes) of a trial."""
    return float(np.linalg.norm(np.asarray(Y_d, float) - np.asarray(Y_j, float)))


def relative_indicators(e: np.ndarray) -> dict[str, np.ndarray]:
    """Table 9.4 columns from ``e = [e_pos_0, e_pos_1, ...]``.

    Returns ``e_pos`` [m], ``rel_to_first`` = e_j / e_0 * 100 [%] and ``rel_change`` =
    |e_j - e_{j-1}| / e_{j-1} * 100 [%] (NaN at j = 0).
    """
    e = np.asarray(e, dtype=float)
    rel_change = np.full_like(e, np.nan)
    rel_change[1:] = np.abs(np.diff(e)) / e[:-1] * 100.0
    return {"e_pos": e, "rel_to_first": e / e[0] * 100.0, "rel_change": rel_change}


def steady_state(norms: np.ndarray, first: int = 20, last: int = 30) -> np.ndarray:
    """Mean of ``norms[..., first:last+1]`` (thesis: iterations 20 to 30, footnote 3)."""
    norms = np.asarray(norms, dtype=float)
    if norms.shape[-1] <= last:
        raise ValueError(f"need iterations 0..{last}; got {norms.shape[-1]}")
    return norms[..., first:last + 1].mean(axis=-1)
