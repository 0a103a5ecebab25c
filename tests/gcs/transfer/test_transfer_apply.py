"""Set-point transfer u2 = M u1 (zero initial state) and a reduced Table 10.2 run."""

import control
import numpy as np
import pytest
import scipy.signal as sig
from numpy.testing import assert_allclose

from gcs.transfer import transfer_setpoints

M = ((0.823, 1.464, 1.0), (0.043, 0.272, 1.0))  # eq. (10.11)
T = 0.05


def _table(n=60):
    t = T * np.arange(n)
    return 0.5 * np.sin(t) + 0.2 * np.cos(3 * t) + 0.1


def test_identity_map_and_zero_input():
    u = _table()
    for method in ("foh", "zoh", "tustin"):
        assert_allclose(transfer_setpoints(((1.0,), (1.0,)), u, T, method), u, atol=1e-12)
        assert_allclose(transfer_setpoints(M, np.zeros(10), T, method), 0.0, atol=0)


def test_foh_is_the_response_to_the_linear_interpolation_from_rest():
    u = _table()
    sub = 200  # fine grid of the independent simulation (lsim, linear interpolation)
    t = T * np.arange(u.size)
    tf_ = np.linspace(0.0, t[-1], (u.size - 1) * sub + 1)
    _, y, _ = sig.lsim(sig.lti(*M), np.interp(tf_, t, u), tf_, X0=None, interp=True)
    assert_allclose(transfer_setpoints(M, u, T, "foh"), y[::sub], rtol=1e-6, atol=1e-8)


def test_zoh_matches_c2d_filter_from_rest():
    u = _table()
    Md = control.c2d(control.tf(*M), T, "zoh")
    b, a = (np.ravel(c) for c in control.tfdata(Md))
    assert_allclose(transfer_setpoints(M, u, T, "zoh"), sig.lfilter(b, a, u), atol=1e-10)
    # zero initial state: the first output is the direct feed-through D u(0)
    assert_allclose(transfer_setpoints(M, u, T, "zoh")[0], 0.823 / 0.043 * u[0], rtol=1e-10)


def test_two_axes_and_errors():
    U = np.column_stack([_table(), -_table()])
    out = transfer_setpoints(M, U, T)
    assert out.shape == U.shape
    assert_allclose(out[:, 1], -out[:, 0], atol=1e-12)
    with pytest.raises(ValueError, match="method"):
        transfer_setpoints(M, _table(), T, "euler")
    with pytest.raises(ValueError, match="t_ilc"):
        transfer_setpoints(M, _table(), 0.0)


def test_reduced_table_10_2_gives_a_large_reduction():
    from studies.table_10_2 import main

    (r,) = main(["--samples", "6", "--workers", "1"])
    # thesis: 82 % (100 samples); with 6 samples and seed 0 the reduction is ~83 %, the
    # acceptance floor is 70 %
    assert r["reduction"] >= 70.0
    assert r["first"]["No TL"][0] > 5.0 and r["first"]["TL"][0] < 2.0
    assert len(r["mean_by_iter"]["TL"]) == 11
