"""`iswhm tables` + `iswhm verify --tables`: the certificate ties the tables to the spec, and tampering is refused
(one bit in a table constant, a spec edit after generation, a hand-edited certificate, missing/extra files)."""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from oracles.networks import ROOT
from iswhm_dsl.cli import main
from iswhm_dsl.codegen import certificate

BASE = ROOT / "tests" / "fixtures" / "defects" / "base.yaml"


def verify_tables(spec: Path, directory: Path, capsys) -> tuple[int, list[dict]]:
    status = main(["verify", str(spec), "--tables", str(directory), "--json"])
    report = json.loads(capsys.readouterr().out)
    findings = [f for c in report["checks"] if c["name"] == "tables" for f in c["findings"]]
    return status, findings


def codes(findings) -> set[str]:
    return {f["code"] for f in findings}


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    root = tmp_path_factory.mktemp("gen")
    spec = root / "pump.yaml"
    shutil.copy(BASE, spec)
    out = root / "tables"
    assert main(["tables", str(spec), "--target", "q31", "--bits", "29", "--target-error", "0.001", "-o", str(out),
                 "--bounds-search", "64"]) == 0
    return spec, out


@pytest.fixture
def copy(generated, tmp_path):
    spec, out = generated
    s2 = tmp_path / "pump.yaml"
    shutil.copy(spec, s2)
    d2 = tmp_path / "tables"
    shutil.copytree(out, d2)
    return s2, d2


def test_clean_tables_verify(copy, capsys):
    spec, d = copy
    status, found = verify_tables(spec, d, capsys)
    assert status == 0, found
    assert codes(found) == {"ISW700"}
    cert = json.loads((d / "pump.cert.json").read_text())
    assert cert["verified"] is True
    assert cert["equivalence"]["method"] in ("sympy", "schwartz-zippel")
    assert cert["equivalence"]["error_probability"] is not None
    assert set(cert["files"]) == {p.name for p in d.iterdir()} - {"pump.cert.json"}
    for name, digest in cert["files"].items():
        assert certificate.sha256((d / name).read_bytes()) == digest
    assert set(cert["bounds"]["posteriors"]) == {"Health_pump", "Health_flowmeter", "Health_ammeter"}
    assert cert["sizes"]["ram_bytes"] > 0 and cert["sizes"]["flash_bytes"] > 0
    assert [c["check"] for c in cert["checks"]][:4] == ["model", "kinds", "structure", "equivalence"]


def flip_word_bit(path: Path, row: int = 3, bit: int = 0, array: str = "param") -> int:
    """Flip one bit of row ``row`` of a q-format word array (``<model>_<array>``) in a tables file."""
    text = path.read_text()
    start = text.index(f"_{array}[")
    body = text.index("{", start) + 1
    nums = list(re.finditer(r"(\d+)u", text[body:]))
    m = nums[row]
    value = int(m.group(1))
    new = value ^ (1 << bit)
    a, b = body + m.start(), body + m.end()
    path.write_text(text[:a] + f"{new}u" + text[b:])
    return value


def test_one_bit_in_a_table_constant_is_refused(copy, capsys):
    spec, d = copy
    flip_word_bit(d / "pump_tables.c", row=3, bit=0)
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert {"ISW704", "ISW707", "ISW708"} <= codes(found)
    row = [f for f in found if f["code"] == "ISW707"][0]
    assert row["location"]["table_row"] == 3 and "param row 3" in row["message"]
    assert row["location"]["path"].endswith("pump_tables.c") and row["location"]["line"] > 1


def test_one_bit_in_a_child_index_is_refused(copy, capsys):
    spec, d = copy
    path = d / "pump_tables.c"
    text = path.read_text()
    start = text.index("_child[")                  # pump_<target>_child
    body = text.index("{", start) + 1
    m = list(re.finditer(r"\d+", text[body:]))[40]
    a, b = body + m.start(), body + m.end()
    path.write_text(text[:a] + str(int(m.group(0)) ^ 1) + text[b:])
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert "ISW707" in codes(found) or "ISW706" in codes(found)
    assert "ISW704" in codes(found)


def test_spec_edit_after_generation_is_stale(copy, capsys):
    spec, d = copy
    text = spec.read_text()
    assert "prior: [0.95, 0.05]" in text
    spec.write_text(text.replace("prior: [0.95, 0.05]", "prior: [0.94, 0.06]"))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert {"ISW705", "ISW708"} <= codes(found)


def test_comment_only_spec_edit_is_not_stale(copy, capsys):
    spec, d = copy
    spec.write_text("# a new comment\n" + spec.read_text())
    status, found = verify_tables(spec, d, capsys)
    assert status == 0, found


def test_hand_edited_certificate_is_refused(copy, capsys):
    spec, d = copy
    path = d / "pump.cert.json"
    text = path.read_text()
    edited = re.sub(r'"bound_float": [0-9.e-]+', '"bound_float": 1e-09', text, count=1)
    assert edited != text
    path.write_text(edited)
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert "ISW703" in codes(found)


def test_rehashed_certificate_with_a_better_bound_is_refused(copy, capsys):
    """Re-computing the integrity hash does not help: the bounds are recomputed by the rebuild."""
    spec, d = copy
    path = d / "pump.cert.json"
    doc = json.loads(path.read_text())
    doc["bounds"]["posteriors"]["Health_pump"]["bound"] = "1/1000000000"
    path.write_text(certificate.with_hash(doc))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert codes(found) & {"ISW709"} and "ISW703" not in codes(found)
    assert any("bounds.posteriors.Health_pump.bound" in f["message"] for f in found)


def test_missing_and_extra_files_are_refused(copy, capsys):
    spec, d = copy
    (d / "iswhm_telemetry.h").unlink()
    (d / "notes.txt").write_text("hello")
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert {"ISW701", "ISW702"} <= codes(found)


def test_hand_edited_evaluator_is_refused(copy, capsys):
    spec, d = copy
    path = d / "iswhm_eval.c"
    text = path.read_text()
    assert "if (zeros > 1u" in text
    path.write_text(text.replace("if (zeros > 1u", "if (zeros > 2u"))
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    assert "ISW704" in codes(found)
    hit = [f for f in found if f["code"] == "ISW704" and f["location"]["path"].endswith("iswhm_eval.c")][0]
    assert hit["location"]["line"] == 1 + text[:text.index("if (zeros > 1u")].count("\n")


def test_generation_is_deterministic(generated, tmp_path):
    spec, out = generated
    again = tmp_path / "again"
    assert main(["tables", str(spec), "--target", "q31", "--bits", "29", "--target-error", "0.001", "-o", str(again),
                 "--bounds-search", "64"]) == 0
    for p in sorted(out.iterdir()):
        assert p.read_bytes() == (again / p.name).read_bytes(), p.name


def test_failed_verification_writes_nothing(tmp_path, capsys):
    out = tmp_path / "none"
    # Q1.15, named, overflows on the rover model (ISW601): refused, exit 1, no directory
    assert main(["tables", str(ROOT / "specs" / "rover" / "rover.yaml"), "--target", "q15@15", "-o", str(out),
                 "--bounds-search", "0"]) == 1
    assert not out.exists()
    assert "ISW601" in capsys.readouterr().err
    # a target error no floor can meet (q15@14 cannot certify 1e-6): refused
    assert main(["tables", str(BASE), "--target", "q15", "--bits", "12", "--target-error", "0.000001", "-o", str(out),
                 "--bounds-search", "0"]) == 1
    assert not out.exists()


def test_bad_target_is_usage_error(tmp_path, capsys):
    assert main(["tables", str(BASE), "--target", "q64", "-o", str(tmp_path / "x")]) == 2
    assert "E504" in capsys.readouterr().err
    assert main(["tables", str(BASE), "--target", "bfp32", "--bits", "12", "-o", str(tmp_path / "x")]) == 2


def test_missing_directory_fails(tmp_path, capsys):
    status, found = verify_tables(BASE, tmp_path / "nowhere", capsys)
    assert status == 1 and codes(found) == {"ISW701"}


def test_one_bit_in_a_lookup_word_is_refused_with_its_row(copy, capsys):
    """The observe-time lookup words are derived from the parameters: one changed bit is a table row that
    differs from the certified circuit, named with its row and line."""
    spec, d = copy
    flip_word_bit(d / "pump_tables.c", row=1, bit=2, array="lk_val")
    status, found = verify_tables(spec, d, capsys)
    assert status == 1
    row = [f for f in found if f["code"] == "ISW707"][0]
    assert "lk_val row 1" in row["message"] and row["location"]["table_row"] == 1
    assert row["location"]["path"].endswith("pump_tables.c") and row["location"]["line"] > 1
