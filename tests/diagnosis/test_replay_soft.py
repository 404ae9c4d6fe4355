"""Soft evidence in a signal trace: a column per state (``VAR=STATE``) of an unmapped SENSOR/CMD
variable, replayed on the float64 target; refused (E711) on every certified-table target, whose
bound analysis covers indicator values 0 and 1 only.

Oracle: the posterior by enumeration of the 3-variable network with exact fractions."""
from __future__ import annotations

import csv
from fractions import Fraction as F

import pytest

from iswhm_dsl.cli import main

SPEC = """model: tiny
variables:
  H: {kind: HEALTH, states: [ok, bad], prior: [0.9, 0.1]}
  S:
    kind: SENSOR
    states: [lo, hi]
    parents: [H]
    cpt: {ok: [0.9, 0.1], bad: [0.2, 0.8]}
    evidence: {signal: volts_mv, thresholds: [5000]}
  T:
    kind: SENSOR
    states: [cold, warm, hot]
    parents: [H]
    cpt: {ok: [0.7, 0.2, 0.1], bad: [0.1, 0.3, 0.6]}
"""
PRIOR = {"ok": F(9, 10), "bad": F(1, 10)}
P_S = {"ok": {"lo": F(9, 10), "hi": F(1, 10)}, "bad": {"lo": F(2, 10), "hi": F(8, 10)}}
P_T = {"ok": [F(7, 10), F(2, 10), F(1, 10)], "bad": [F(1, 10), F(3, 10), F(6, 10)]}


def p_ok(s: str, like=None) -> float:
    w = {h: PRIOR[h] * P_S[h][s] * (sum(l * p for l, p in zip(like, P_T[h])) if like else 1) for h in PRIOR}
    return float(w["ok"] / (w["ok"] + w["bad"]))


TRACE = ("t_ms,volts_mv,T=cold,T=warm,T=hot\n"
         "250,6000,,,\n"          # S = hi, T unobserved
         "500,6000,0.1,0.2,0.7\n"  # soft evidence on T from 500 ms
         "1000,4000,,,\n"         # S = lo, T's likelihood held
         "1500,4000,1,0,0\n")      # T hard-as-soft: cold


@pytest.fixture()
def files(tmp_path):
    (tmp_path / "tiny.yaml").write_text(SPEC)
    (tmp_path / "t.csv").write_text(TRACE)
    return tmp_path


def test_soft_columns_replay_on_float64(files):
    assert main(["replay", str(files / "tiny.yaml"), str(files / "t.csv"), "--target", "float64",
                 "-o", str(files / "o")]) == 0
    rows = list(csv.DictReader((files / "o" / "posteriors.csv").open()))
    want = [p_ok("hi", [F(1, 10), F(2, 10), F(7, 10)]), p_ok("lo", [F(1, 10), F(2, 10), F(7, 10)]),
            p_ok("lo", [1, 0, 0])]
    assert [r["t_ms"] for r in rows] == ["500", "1000", "1500"]
    for r, w in zip(rows, want):
        assert abs(float(r["p:H"]) - w) < 1e-12
    assert float(rows[0]["p:H"]) != pytest.approx(p_ok("hi"), abs=1e-3)  # the soft evidence counts


@pytest.mark.parametrize("target", ["bfp32", "q31", "q15", "float32"])
def test_soft_columns_refused_on_certified_targets(files, capsys, target):
    argv = ["replay", str(files / "tiny.yaml"), str(files / "t.csv"), "-o", str(files / "o"), "--target", target]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "t.csv:1:15: error[E711]" in err and "bound" in err and "float64" in err
    assert not (files / "o").exists()


def test_float64_without_soft_columns_agrees_with_enumeration(files):
    (files / "h.csv").write_text("t_ms,volts_mv\n500,6000\n1000,4000\n")
    assert main(["replay", str(files / "tiny.yaml"), str(files / "h.csv"), "--target", "float64",
                 "-o", str(files / "o")]) == 0
    rows = list(csv.DictReader((files / "o" / "posteriors.csv").open()))
    assert [abs(float(r["p:H"]) - w) < 1e-12 for r, w in zip(rows, [p_ok("hi"), p_ok("lo")])] == [True, True]


@pytest.mark.parametrize("body, code, where", [
    ("t_ms,volts_mv,T=cold,T=warm\n0,1,0.5,0.5\n", "E712", ":1:15"),        # T=hot missing
    ("t_ms,volts_mv,T=cold,T=warm,T=hot\n0,1,0.5,,0.5\n", "E712", ":2:5"),  # partly filled
    ("t_ms,volts_mv,T=cold,T=warm,T=hot\n0,1,0.5,-1,0.5\n", "E712", ":2:9"),  # negative
    ("t_ms,volts_mv,T=cold,T=warm,T=hot\n0,1,0,0,0\n", "E712", ":2:5"),     # all zero
    ("t_ms,volts_mv,T=cold,T=warm,T=hot\n0,1,nan,1,1\n", "E705", ":2:5"),
    ("t_ms,volts_mv,T=cold,T=warm,T=icy\n0,1,1,1,1\n", "E702", ":1:29"),    # unknown state
    ("t_ms,volts_mv,S=lo,S=hi\n0,1,1,1\n", "E712", ":1:15"),                # S has a mapping
    ("t_ms,volts_mv,H=ok,H=bad\n0,1,1,1\n", "E702", ":1:15"),               # not a SENSOR/CMD
])
def test_bad_soft_columns_are_located(files, capsys, body, code, where):
    (files / "b.csv").write_text(body)
    assert main(["replay", str(files / "tiny.yaml"), str(files / "b.csv"), "--target", "float64",
                 "-o", str(files / "o")]) == 2
    err = capsys.readouterr().err
    assert f"b.csv{where}: error[{code}]" in err and "Traceback" not in err
