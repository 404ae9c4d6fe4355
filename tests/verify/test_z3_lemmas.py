"""z3 lemmas: proved for every target's exact integer semantics; a false lemma yields a counterexample; a
forced timeout yields unknown, which is never reported as proved (neither by the lemma nor by the check)."""
from __future__ import annotations

import json

from z3 import And, BitVec, Implies, LShR, UDiv, ULE, ZeroExt

from iswhm_dsl.cli import main
from iswhm_dsl.targets.registry import get_target
from iswhm_dsl.verify.analysis import z3_lemmas
from iswhm_dsl.verify.analysis.z3_lemmas import LemmaResult, prove


def test_fixed_lemmas_proved_for_q15_q31_and_a_parameterised_format():
    for name in ("q15", "q31", "q31@30", "q15@12"):
        results = z3_lemmas.lemmas_for(get_target(name))
        assert len(results) == 7
        assert all(r.status == "proved" for r in results), [(r.name, r.status, r.detail) for r in results]


def test_bfp_lemmas_proved_and_float32_only_assumed():
    results = z3_lemmas.lemmas_for(get_target("bfp32"))
    assert {r.name for r in results} >= {"bfp-round", "bfp-add-align", "bfp-div"}
    assert all(r.proved for r in results), [(r.name, r.status) for r in results]
    f = z3_lemmas.lemmas_for(get_target("float32"))
    assert [r.status for r in f] == ["assumed"] and not f[0].proved


def test_false_lemma_gives_a_counterexample():
    # a rounding error below a quarter LSB is false for round-half-up
    def build(c):
        p = BitVec("p", 32, ctx=c)
        r = LShR(p + (1 << 14), 15)
        R, P = ZeroExt(2, r), ZeroExt(2, p)
        return Implies(ULE(p, (2 ** 16 - 1) ** 2), And(ULE(R << 15, P + (1 << 13)), ULE(P, (R << 15) + (1 << 13))))
    res = prove("quarter-lsb", "false on purpose", build)
    assert res.status == "counterexample" and not res.proved and "p =" in res.detail


def _bit_blasted_division(c):
    # the q31 posterior division lemma without the division identity: z3 must bit-blast a 64-bit divider
    d, f = BitVec("d", 32, ctx=c), BitVec("f", 32, ctx=c)
    N = ZeroExt(34, d) << 31
    fz = ZeroExt(34, f)
    q = UDiv(N + LShR(fz, 1), fz)
    return Implies(f != 0, And(ULE(2 * (q * fz), 2 * N + fz), ULE(2 * N, 2 * (q * fz) + fz)))


def test_forced_timeout_is_unknown_not_proved():
    res = prove("bit-blasted-division", "hard on purpose", _bit_blasted_division, timeout_ms=200)
    assert res.status == "unknown"
    assert not res.proved


def test_check_reports_unknown_lemma_as_isw603(monkeypatch, capsys, tmp_path):
    unknown = prove("bit-blasted-division", "hard on purpose", _bit_blasted_division, timeout_ms=200)
    assert unknown.status == "unknown"
    real = z3_lemmas.lemmas_for

    def with_unknown(target, timeout_ms=z3_lemmas.DEFAULT_TIMEOUT_MS):
        return real(target, timeout_ms) + [unknown]

    monkeypatch.setattr(z3_lemmas, "lemmas_for", with_unknown)
    from oracles.networks import SPECS

    status = main(["verify", str(SPECS / "examples" / "filesystem.yaml"), "--bits", "bfp32", "--bounds-search", "0",
                   "--json"])
    report = json.loads(capsys.readouterr().out)
    assert status == 1
    bounds = next(c for c in report["checks"] if c["name"] == "bounds")
    codes = [f["code"] for f in bounds["findings"]]
    assert "ISW603" in codes
    proved_note = next(f["message"] for f in bounds["findings"] if f["code"] == "ISW606")
    assert "bit-blasted-division" not in proved_note
    lemma = next(x for x in bounds["facts"]["targets"]["bfp32"]["lemmas"] if x["name"] == "bit-blasted-division")
    assert lemma["status"] == "unknown"


def test_lemma_result_serialises():
    r = LemmaResult("x", "y", "proved", 0.1234567)
    assert r.to_dict() == {"name": "x", "statement": "y", "status": "proved", "seconds": 0.123, "detail": ""}
