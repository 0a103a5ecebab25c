"""Reference implementations of thesis Ch. 3-4: congelation-of-variables adaptive control.

* :mod:`studies.congelation.scalar` -- scalar plant eq. (3.57), Controllers A/B/C (Table 3.1).
* :mod:`studies.congelation.spacecraft` -- non-rigid spacecraft eq. (4.1), detumbling
  (eqs. 4.10, 4.12) and tracking Controllers A/B/C (Table 4.1).
* :mod:`studies.congelation.robust` -- sigma-modification (eq. 3.46), the tanh robust term
  and its bound (eq. 3.27), element-wise absolute value and "plus" (Lemma 1, Lemma 2,
  eq. 4.33).
* :mod:`studies.congelation.metrics` -- error norms and amplitude spectra.
* :mod:`studies.congelation.report` -- table printing and figures (matplotlib, Agg).

The projection operators live in :mod:`fcc.adaptive.projection`, shared with the FCC's
MRAC; the robustness terms are used by these studies only.
"""
