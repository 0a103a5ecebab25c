"""Reference implementations of thesis Ch. 3-4: congelation-of-variables adaptive control.

* :mod:`studies.congelation.scalar` -- scalar plant eq. (3.57), Controllers A/B/C (Table 3.1).
* :mod:`studies.congelation.spacecraft` -- non-rigid spacecraft eq. (4.1), detumbling
  (eqs. 4.10, 4.12) and tracking Controllers A/B/C (Table 4.1).
* :mod:`studies.congelation.metrics` -- error norms and amplitude spectra.
* :mod:`studies.congelation.report` -- table printing and figures (matplotlib, Agg).

The shared operators (projection, sigma-modification, tanh bound, Lemma 1-2) live in
:mod:`fcc.adaptive`, reused by the FCC's MRAC.
"""
