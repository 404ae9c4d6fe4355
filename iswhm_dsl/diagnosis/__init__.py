"""Diagnosis tests for any health model: replay of logged signal traces, diagnosis case files
(``iswhm test``) and model-based fault campaigns. Sits after ``nxt_sim`` (a case may take its
signals from a rover scenario); docs/diagnosis-tests.md describes the formats."""
