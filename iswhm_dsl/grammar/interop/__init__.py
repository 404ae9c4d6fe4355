"""Conversions between a :class:`~iswhm_dsl.model.Model` and pgmpy / pyAgrum objects (docs/api.md).

``to_pgmpy`` / ``from_pgmpy``: pgmpy's ``DiscreteBayesianNetwork`` (``BayesianNetwork`` on older
pgmpy) with one ``TabularCPD`` per variable, state names kept. ``to_pyagrum`` / ``from_pyagrum``:
``pyagrum.BayesNet`` with labelled variables. Both libraries store doubles: ``to_*`` sends
``float(p)``; ``from_*`` reads each double back as the shortest decimal that round-trips
(``Fraction(repr(x))``), so CPTs written with decimals come back exact, and rows off from 1 only by
float rounding are renormalised with a W211 warning (as the file importers do). The node kind goes
along with the clamp state, the deterministic flag and the module instance, as attributes (pgmpy: the
graph node's ``kind``, ``clamp``, ...; pyAgrum: the variable's description ``kind=HEALTH;clamp=...``). The packages are imported inside the functions: they stay optional.
"""
from __future__ import annotations

from iswhm_dsl.grammar.interop.pgmpy_conv import from_pgmpy, to_pgmpy
from iswhm_dsl.grammar.interop.pyagrum_conv import from_pyagrum, to_pyagrum

__all__ = ["from_pgmpy", "from_pyagrum", "to_pgmpy", "to_pyagrum"]
