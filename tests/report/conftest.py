"""Shared specs for the report tests: a hostile spec whose text holds markup, with one finding."""
from __future__ import annotations

import pytest

HOSTILE = """\
model: "evil<script>&"
description: "A <script>alert(1)</script> & friends"
variables:
  H: {kind: HEALTH, states: [ok, "bad<b>"], prior: [0.9, 0.1], description: "<script>x</script> & y"}
  S:
    kind: SENSOR
    states: [lo, hi]
    parents: [H]
    description: "reads <i>&amp;"
    cpt: {ok: [0.9, 0.1], "bad<b>": [0.2, 0.8]}
  Deaf: {kind: HEALTH, states: [ok, bad], prior: [0.95, 0.05], description: "no sensor sees me & <u>"}
"""


@pytest.fixture
def hostile(tmp_path):
    path = tmp_path / "hostile.yaml"
    path.write_text(HOSTILE, encoding="utf-8")
    return path
