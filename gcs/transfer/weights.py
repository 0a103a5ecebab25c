"""Frequency weight of the transfer-map synthesis (thesis §10.3, MATLAB ``makeweight``)."""

from __future__ import annotations

import math

import control

__all__ = ["makeweight"]


def makeweight(dcgain: float, wc: float, hfgain: float) -> control.TransferFunction:
    """First-order weight with |W(0)| = ``dcgain``, |W(j wc)| = 1, |W(j inf)| = ``hfgain``.

    .. math::

        W(s) = \\frac{h s + d b}{s + b}, \\qquad
        b = \\omega_c \\sqrt{\\frac{1 - h^2}{d^2 - 1}}

    (``d`` = ``dcgain``, ``h`` = ``hfgain``), the first-order form of MATLAB's
    ``makeweight(dcgain, wc, hfgain)``.  ``makeweight(40, 2, 0.99)`` (§10.3) gives
    ``W(s) = (0.99 s + 0.28222) / (s + 0.0070556)``.

    Parameters
    ----------
    dcgain, hfgain : float
        Gains at zero and infinite frequency (> 0, on opposite sides of 1).
    wc : float
        Gain cross-over frequency [rad/s], > 0.
    """
    if not (dcgain > 0 and hfgain > 0):
        raise ValueError(f"makeweight: dcgain = {dcgain}, hfgain = {hfgain}, both must be > 0")
    if not wc > 0:
        raise ValueError(f"makeweight: wc = {wc}, must be > 0")
    if (dcgain - 1.0) * (hfgain - 1.0) >= 0:
        raise ValueError(f"makeweight: dcgain = {dcgain} and hfgain = {hfgain} must lie on "
                         "opposite sides of 1 for a crossover |W(j wc)| = 1")
    b = wc * math.sqrt((1.0 - hfgain**2) / (dcgain**2 - 1.0))
    return control.tf([hfgain, dcgain * b], [1.0, b])
