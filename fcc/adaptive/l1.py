"""L1 adaptive augmentation of the PX4 position loop (thesis §10.4.1, Fig. 10.8).

The FCC streams PX4 ``trajectory_setpoint`` s (position, velocity, acceleration
feed-forward) so the stock cascade stays in the loop; the L1 element adds an adaptive
acceleration to the feed-forward so that the closed loop behaves, per horizontal axis, as
the *linear reference model* of the nominal PX4 cascade:

.. math::

    \\dot p = v, \\qquad \\dot v = b\\,\\big(a_{ff} + K_v(K_p(p_{sp} - p) + v_{sp} - v)\\big)
    + \\sigma(t), \\qquad b = \\frac{1}{1 + K_d}

(``MPC_XY_P`` = :math:`K_p`, ``MPC_XY_VEL_P_ACC`` = :math:`K_v`, ``MPC_XY_VEL_D_ACC`` =
:math:`K_d`: PX4 differentiates the measured velocity, so the achieved acceleration is
:math:`1/(1+K_d)` of the commanded one). Mass and drag changes, the PX4 integrator and the
attitude lag all end up in the lumped, matched uncertainty :math:`\\sigma(t)`. The
architecture is the standard L1 one (Hovakimyan & Cao, 2010, §2.2 / §3.1):

.. math::

    \\dot{\\hat v} &= b\\,(a_{ff} + K_v(\\cdots)) + \\hat\\sigma - a_s(\\hat v - v)
        \\quad &\\text{(state predictor)}\\\\
    \\dot{\\hat\\sigma} &= \\Gamma\\,\\mathrm{Proj}(\\hat\\sigma, -p_s\\tilde v),
        \\;\\tilde v = \\hat v - v,\\; p_s = 1/(2 a_s) \\quad &\\text{(fast adaptation)}\\\\
    u_{ad} &= -C(s)\\,\\hat\\sigma / b, \\quad C(s) = \\frac{\\omega_c}{s + \\omega_c}
        \\quad &\\text{(low-pass filter)}

and the set-point sent is ``(p_d, v_d, a_d / b + u_ad)``: the feed-forward is scaled by
``1/b`` so that the reference model tracks ``p_d`` exactly (``v' = a_d`` when ``p = p_d``).
The set-point link delay ``delay`` is known: the predictor uses the set-point sent
``delay`` seconds ago (what PX4 applies now), so the delayed action of :math:`u_{ad}` is
not mistaken for uncertainty. The caller may send the reference ``delay`` ahead (the
eight-shape study does).

:math:`p_s` solves the scalar Lyapunov equation :math:`-2a_s p_s = -1`. The predictor
error and the adaptation form the loop :math:`s^2 + a_s s + \\Gamma p_s`; :math:`\\Gamma`
is set by its damping, not only by the sampling: with :math:`a_s = 10`,
:math:`\\Gamma = 2\\cdot 10^4` (31.6 rad/s, :math:`\\zeta = 0.16`) :math:`\\hat\\sigma`
oscillated at ~30 rad/s up to its projection bound in a SITL hover; the default
:math:`4\\cdot 10^3` gives 14 rad/s at :math:`\\zeta = 0.35` (docs/adaptive.md, "ILC on
the L1 loop"). The robustness/performance trade-off is set by :math:`\\omega_c` against
the loop delay (:math:`\\omega_c\\tau < \\pi/2` for the filtered loop).

The divergence check compares the vehicle with the *ideal reference system* (the reference
model driven by the same applied set-points, :math:`\\sigma = 0`), not with the set-point:
a learnt ILC table leads the vehicle by metres.

Safety as in :mod:`fcc.adaptive.cascade`: the projection keeps ``|sigma_hat| <=
sigma_max``, ``|u_ad| <= u_max``, and a latched fallback flag on NaN, estimate loss or a
diverging tracking error.

References
----------
Thesis §10.4.1, Remark 55, Fig. 10.8; N. Hovakimyan, C. Cao, *L1 Adaptive Control Theory*,
SIAM 2010; Z. Wu et al., "L1Quad: L1 adaptive augmentation of geometric control for agile
quadrotors", 2023 (the same predictor on a PX4-like cascade).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from fcc.adaptive.cascade import VehicleState
from fcc.adaptive.projection import rectangular_projection

__all__ = ["L1Augmentation", "L1Design", "TrajectoryCommand"]


@dataclass(frozen=True)
class L1Design:
    """Parameters (SI units, per horizontal axis).

    K_p, K_v, K_d : the PX4 gains ``MPC_XY_P`` [1/s], ``MPC_XY_VEL_P_ACC`` [1/s],
        ``MPC_XY_VEL_D_ACC`` [-] of the reference model.
    a_s : predictor error pole [rad/s].
    Gamma : adaptation gain [1/s^2 per (m/s)], fast.
    omega_c : low-pass filter bandwidth [rad/s].
    sigma_max : projection bound on ``|sigma_hat|`` [m/s^2].
    u_max : limit on the adaptive acceleration ``|u_ad|`` [m/s^2].
    delay : known set-point link delay [s].
    e_max : distance [m] between the vehicle and the ideal reference system (the
        reference model driven by the same set-points, sigma = 0) above which it diverges.
    estimate_timeout : age of the state [s] after which the estimate is lost.
    """

    K_p: float = 0.9
    K_v: float = 4.13
    K_d: float = 1.2
    a_s: float = 10.0
    Gamma: float = 4000.0
    omega_c: float = 8.0
    sigma_max: float = 8.0
    u_max: float = 6.0
    delay: float = 0.11
    e_max: float = 2.0
    estimate_timeout: float = 0.2

    def __post_init__(self) -> None:
        for name in ("K_p", "K_v", "a_s", "Gamma", "omega_c", "sigma_max", "u_max", "e_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"L1Design.{name} = {v!r}, must be finite and > 0")
        if not (self.K_d >= 0 and self.delay >= 0):
            raise ValueError(f"L1Design: K_d = {self.K_d!r} and delay = {self.delay!r} "
                             "must be >= 0")

    @property
    def b(self) -> float:
        """Input gain of the reference model, 1/(1 + K_d)."""
        return 1.0 / (1.0 + self.K_d)

    @property
    def p_s(self) -> float:
        """Solution of the predictor's Lyapunov equation -2 a_s p = -1."""
        return 0.5 / self.a_s

    @staticmethod
    def from_params(params, **kw) -> L1Design:
        """Reference model from a PX4 parameter store (``params["MPC_XY_P"]`` ...)."""
        return L1Design(K_p=float(params["MPC_XY_P"]), K_v=float(params["MPC_XY_VEL_P_ACC"]),
                        K_d=float(params["MPC_XY_VEL_D_ACC"]), **kw)


@dataclass(frozen=True)
class TrajectoryCommand:
    """PX4 trajectory set-point content (NED; NaN = not set); ``ok = False`` -> fall back."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    ok: bool
    reason: str = ""


class L1Augmentation:
    """Clock-free L1 element: ``update(t, state, p_d, v_d, a_d) -> TrajectoryCommand``."""

    def __init__(self, design: L1Design, enabled: bool = True):
        self.design = design
        self.enabled = enabled  # False: same set-points, no adaptation (the stock baseline)
        self.reset()

    def reset(self) -> None:
        self.v_hat: NDArray[np.float64] | None = None
        self.sigma_hat = np.zeros(2)
        self.u_ad = np.zeros(2)
        self.v_tilde = np.zeros(2)
        self._sent: deque[tuple[float, NDArray, NDArray, NDArray, NDArray]] = deque()
        self.p_ref: NDArray[np.float64] | None = None  # ideal reference system (sigma = 0)
        self.v_ref = np.zeros(2)
        self._t_last: float | None = None
        self.fallback = False
        self.reason = ""

    def _applied(self, t: float) -> tuple[NDArray, NDArray, NDArray, NDArray] | None:
        """The set-point sent ``delay`` ago: what PX4 applies at ``t``."""
        d = self.design.delay
        while len(self._sent) > 1 and self._sent[1][0] <= t - d + 1e-9:
            self._sent.popleft()
        if not self._sent or self._sent[0][0] > t - d + 1e-9:
            return None
        _, p, v, a, a_nom = self._sent[0]
        return p, v, a, a_nom

    def _fail(self, reason: str, p_d: NDArray) -> TrajectoryCommand:
        if not self.fallback:
            self.fallback = True
            self.reason = reason
        nan = np.full(3, math.nan)
        return TrajectoryCommand(p_d.copy(), nan, nan.copy(), False, self.reason)

    def update(self, t: float, state: VehicleState, p_d: ArrayLike, v_d: ArrayLike,
               a_d: ArrayLike) -> TrajectoryCommand:
        """One step: reference ``p_d, v_d, a_d`` (NED, 3 each; z passed through)."""
        D = self.design
        p_d = np.asarray(p_d, dtype=float)
        v_d = np.asarray(v_d, dtype=float)
        a_d = np.asarray(a_d, dtype=float)
        if self.fallback:
            return self._fail(self.reason, p_d)
        vec = np.concatenate([state.position, state.velocity, p_d, v_d[:2], a_d[:2]])
        if not np.all(np.isfinite(vec)):
            return self._fail("nan input", p_d)
        if not state.valid:
            return self._fail("estimate lost", p_d)
        if t - state.t > D.estimate_timeout:
            return self._fail(f"estimate stale ({t - state.t:.2f} s)", p_d)
        x, v = state.position[:2], state.velocity[:2]
        dt = 0.0 if self._t_last is None else min(max(t - self._t_last, 0.0), 0.04)
        self._t_last = t
        if self.v_hat is None:
            self.v_hat = v.copy()
        if self.p_ref is None:
            self.p_ref, self.v_ref = x.copy(), v.copy()
        applied = self._applied(t)
        if dt > 0.0 and applied is not None:
            self._step_reference(dt, applied[0], applied[1], applied[3])
        if self.enabled and dt > 0.0 and applied is not None:
            p_sp, v_sp, a_ff, _ = applied
            b = D.b
            a_model = b * (a_ff + D.K_v * (D.K_p * (p_sp - x) + v_sp - v))
            self.v_tilde = self.v_hat - v
            # fast adaptation with projection: sigma' = Gamma Proj(sigma, -p_s v~)
            s_dot = D.Gamma * rectangular_projection(self.sigma_hat, -D.p_s * self.v_tilde,
                                                     D.sigma_max)
            self.sigma_hat = np.clip(self.sigma_hat + dt * s_dot, -D.sigma_max, D.sigma_max)
            # state predictor: v^' = b(a_ff + K_v(...)) + sigma^ - a_s (v^ - v)
            self.v_hat = self.v_hat + dt * (a_model + self.sigma_hat - D.a_s * self.v_tilde)
            # low-pass filter C(s) = w_c/(s + w_c) on -sigma^/b (exact for a held input)
            k = 1.0 - math.exp(-D.omega_c * dt)
            self.u_ad = np.clip(self.u_ad + k * (-self.sigma_hat / b - self.u_ad),
                                -D.u_max, D.u_max)
        elif applied is None:
            self.v_hat = v.copy()
        a_cmd = np.array([a_d[0] / D.b + self.u_ad[0], a_d[1] / D.b + self.u_ad[1],
                          a_d[2] if np.isfinite(a_d[2]) else math.nan])
        if not np.all(np.isfinite(a_cmd[:2])):
            return self._fail("nan output", p_d)
        a_nom = np.array([a_d[0], a_d[1]]) / D.b
        self._sent.append((t, p_d[:2].copy(), v_d[:2].copy(), a_cmd[:2].copy(), a_nom))
        # divergence is measured against the ideal reference system driven by the same
        # set-points, not against the set-point itself: a learnt table (ILC) legitimately
        # leads the vehicle by metres (|G(j pi)| ~ 0.2 for eq. 9.12)
        if float(np.linalg.norm(self.p_ref - x)) > D.e_max:
            return self._fail("diverging error", p_d)
        return TrajectoryCommand(p_d.copy(), v_d.copy(), a_cmd, True)

    def _step_reference(self, dt: float, p_sp: NDArray, v_sp: NDArray, a_nom: NDArray) -> None:
        """The ideal reference system (the reference model with sigma = 0, u_ad = 0) driven
        by the applied set-point; semi-implicit Euler (stable for dt * b K_v < 2)."""
        D = self.design
        a = D.b * (a_nom + D.K_v * (D.K_p * (p_sp - self.p_ref) + v_sp - self.v_ref))
        self.v_ref = self.v_ref + dt * a
        self.p_ref = self.p_ref + dt * self.v_ref

    def status(self) -> dict[str, object]:
        """Internals for the FCC status and the log (JSON-friendly)."""
        return {
            "controller": "l1" if self.enabled else "px4",
            "sigma_hat": self.sigma_hat.tolist(),
            "u_ad": self.u_ad.tolist(),  # low-pass filter state
            "v_hat": None if self.v_hat is None else self.v_hat.tolist(),
            "v_tilde": self.v_tilde.tolist(),
            "p_ref": None if self.p_ref is None else self.p_ref.tolist(),
            "fallback": self.fallback,
            "reason": self.reason,
        }
