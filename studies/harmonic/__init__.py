"""Harmonic control (thesis Part II, Ch. 5-7): a reusable HC core and the studies built on it.

Modules: :mod:`core` (T-matrix, HC laws, bounds), :mod:`htf` (HTF/HTM of LTP systems),
:mod:`analysis` (harmonic extraction and synthesis), :mod:`abs_breadboard` and
:mod:`abs_sim` (Ch. 6 active balancing system), :mod:`acsr` (Ch. 7 synthetic helicopter).
"""
