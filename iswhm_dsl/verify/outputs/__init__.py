"""Renderers of a verification :class:`~iswhm_dsl.verify.pipeline.Report`: text, JSON, JUnit XML, SARIF 2.1.0.

Every renderer is a pure function of the report (no clock, no host name), so the same input gives
byte-identical output; durations appear only when ``timings=True``.
"""
