"""Closed-loop identification recovers eq. (9.12) from noisy set-point/position data."""

import control
import numpy as np
import pytest
import scipy.signal as sig
from numpy.testing import assert_allclose

from gcs.learning.sysid import d2c, identify

G912 = control.tf([0.08, 1.94], [1, 1.752, 2.01])
DT, DELAY = 0.05, 5  # t_ILC of §9.4.4; 0.25 s dead time


def _flight_like_record(seed, T=1200, noise=0.01, hover=0.4):
    """Set-point steps (held 0.5-2 s) around a hover point, loop at rest there at k = 0."""
    rng = np.random.default_rng(seed)
    u = np.full(T, hover)
    k = 20
    while k < T:
        L = int(rng.integers(10, 40))
        u[k:k + L] = hover + rng.uniform(-1.0, 1.0)
        k += L
    sysd = control.sample_system(control.ss(G912), DT, method="zoh")
    A, B, C, D = (np.asarray(M) for M in (sysd.A, sysd.B, sysd.C, sysd.D))
    x_eq = np.linalg.solve(np.eye(2) - A, B[:, 0] * hover)
    ud = np.concatenate([np.full(DELAY, hover), u])[:T]
    _, y, _ = sig.dlsim((A, B, C, D, DT), ud, x0=x_eq)
    return u, y[:, 0] + noise * rng.standard_normal(T)


@pytest.fixture(scope="module")
def model():
    u, y = _flight_like_record(seed=2)
    return identify(u, y, DT, order=2, max_delay=8)


def test_poles_within_5_percent_and_delay(model):
    true = np.sort_complex(np.roots([1, 1.752, 2.01]))
    est = np.sort_complex(model.poles("zoh"))
    assert np.max(np.abs(est - true) / np.abs(true)) < 0.05  # acceptance bound of issue 5
    assert model.delay_steps == DELAY
    assert model.delay == pytest.approx(0.25)
    assert model.fit > 90.0


def test_dc_gain_and_lifted_model(model):
    tf = model.continuous_tf("zoh")
    assert control.dcgain(tf) == pytest.approx(1.94 / 2.01, rel=0.03)
    lifted = model.lifted(100, n_axes=2)
    assert lifted.shift == DELAY + 1 and lifted.n_axes == 2
    assert "e^{-0.250 s}" in model.report()


def test_tustin_inverse_roundtrip():
    sysd = control.sample_system(control.ss(G912), DT, method="tustin")
    Ac, Bc, Cc, Dc = d2c(sysd.A, sysd.B, sysd.C, sysd.D, DT, "tustin")
    back = control.ss2tf(control.ss(Ac, Bc, Cc, Dc))
    w = np.logspace(-1, 1.5, 20)
    assert_allclose(back(1j * w), G912(1j * w), rtol=1e-9)
    sysz = control.sample_system(control.ss(G912), DT, method="zoh")
    Ac, Bc, Cc, Dc = d2c(sysz.A, sysz.B, sysz.C, sysz.D, DT, "zoh")
    assert_allclose(control.ss2tf(control.ss(Ac, Bc, Cc, Dc))(1j * w), G912(1j * w), rtol=1e-8)


def test_nfoursid_backend_agrees():
    u, y = _flight_like_record(seed=3, T=800)
    m = identify(u, y, DT, max_delay=0, delay=DELAY, method="nfoursid")
    true = np.sort_complex(np.roots([1, 1.752, 2.01]))
    assert np.max(np.abs(np.sort_complex(m.poles()) - true) / np.abs(true)) < 0.05
