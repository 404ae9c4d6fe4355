"""``iswhm verify``: exit statuses, strictness, report formats (JUnit against an XSD, SARIF against
a JSON schema), byte-identical reports, atomic writes, and the rover spec verifying clean."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from iswhm_dsl.cli import main

ROOT = Path(__file__).resolve().parents[2]
DEFECTS = ROOT / "tests" / "fixtures" / "defects"
SCHEMAS = ROOT / "tests" / "fixtures" / "verify_schemas"
ROVER = ROOT / "specs" / "rover" / "rover.yaml"


def verify(*args: str) -> int:
    return main(["verify", *map(str, args)])


def test_rover_verifies_clean(capsys):
    if not ROVER.exists():
        pytest.skip("specs/rover/rover.yaml not written yet")
    assert verify(ROVER, "--strict", "--json") == 0
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] and report["totals"]["error"] == 0 and report["totals"]["warning"] == 0
    eq = next(c for c in report["checks"] if c["name"] == "equivalence")
    assert eq["facts"]["equivalent"] is True
    assert eq["facts"]["error_probability"] < 1e-100


def test_text_output_groups_by_check_and_ends_with_summary(capsys):
    assert verify(DEFECTS / "s12_unused_status.yaml") == 0          # a warning only
    out = capsys.readouterr().out.splitlines()
    heads = [line.split("]")[0][1:] for line in out if line.startswith("[")]
    assert heads == ["model", "kinds", "structure", "equivalence", "diagnosability"]
    kinds_at = next(i for i, line in enumerate(out) if line.startswith("[kinds]"))
    assert "warning[ISW208]" in out[kinds_at + 1]
    assert out[-1].startswith("PASSED: 5 checks") and "1 warning(s)" in out[-1]


def test_strict_makes_warnings_fail(capsys):
    assert verify(DEFECTS / "s12_unused_status.yaml", "--strict") == 1
    assert capsys.readouterr().out.splitlines()[-1].startswith("FAILED")


def test_unusable_input_exits_2(tmp_path, capsys):
    assert verify(tmp_path / "missing.yaml") == 2
    assert "error[E001]" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("variables: [unclosed\n")
    assert verify(bad) == 2
    assert "Traceback" not in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        verify(DEFECTS / "base.yaml", "--trials", "0")
    assert exc.value.code == 2


def test_junit_report_validates_and_shows_failures(tmp_path):
    path = tmp_path / "out" / "verify.xml"
    assert verify(DEFECTS / "base.yaml", "--circuit", DEFECTS / "c01_param_changed.json", "--junit", path) == 1
    try:
        import xmlschema                      # optional extra check against the XSD
    except ImportError:
        xmlschema = None
    if xmlschema is not None:
        xmlschema.XMLSchema(str(SCHEMAS / "junit.xsd")).validate(str(path))
    root = ET.parse(path).getroot()
    # the XSD's structure, asserted directly (so the test means something without xmlschema)
    assert set(root.attrib) <= {"name", "tests", "failures", "errors", "skipped", "time"}
    for suite in root:
        assert suite.tag == "testsuite" and {"name", "tests"} <= set(suite.attrib)
        tags = [child.tag for child in suite]
        assert tags[0] == "properties" and tags[-2:] == ["system-out", "system-err"]
        assert set(tags[1:-2]) <= {"testcase"}
        for prop in suite.find("properties"):
            assert prop.tag == "property" and set(prop.attrib) == {"name", "value"}
        for case in suite.findall("testcase"):
            assert {"name", "classname"} <= set(case.attrib) and float(case.get("time", "0")) >= 0
            kids = [k.tag for k in case]
            assert len([k for k in kids if k in ("failure", "error", "skipped")]) <= 1
            assert set(kids) <= {"failure", "error", "skipped", "system-out", "system-err"}
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert [s.get("name") for s in suites] == ["iswhm.model", "iswhm.kinds", "iswhm.structure",
                                               "iswhm.equivalence", "iswhm.diagnosability"]
    for s in suites:
        cases = s.findall("testcase")
        assert int(s.get("tests")) == len(cases) > 0
        assert int(s.get("failures")) == sum(1 for c in cases if c.find("failure") is not None)
        assert int(s.get("skipped")) == sum(1 for c in cases if c.find("skipped") is not None)
    failed = {c.get("name").split()[0]: c.find("failure") for s in suites for c in s.findall("testcase")
              if c.find("failure") is not None}
    assert set(failed) == {"ISW407", "ISW501"}
    assert "node 19" in failed["ISW407"].get("message")
    assert int(root.get("failures")) == 2
    diag = suites[4]
    assert all(c.find("skipped") is not None for c in diag.findall("testcase"))


def test_sarif_report_validates_and_locates(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")

    path = tmp_path / "verify.sarif"
    assert verify(DEFECTS / "s01_row_not_normalised.yaml", "--sarif", path) == 1
    log = json.loads(path.read_text())
    schema = json.loads((SCHEMAS / "sarif-2.1.0-subset.schema.json").read_text())
    jsonschema.validate(log, schema, format_checker=jsonschema.FormatChecker())
    run = log["runs"][0]
    rules = run["tool"]["driver"]["rules"]
    ids = [r["id"] for r in rules]
    assert len(ids) == len(set(ids)) and "ISW107" in ids and all(r["shortDescription"]["text"] for r in rules)
    (res,) = [r for r in run["results"] if r["ruleId"] == "ISW107"]
    assert rules[res["ruleIndex"]]["id"] == "ISW107"
    assert res["level"] == "error"
    phys = res["locations"][0]["physicalLocation"]
    assert phys["artifactLocation"]["uri"].endswith("tests/fixtures/defects/s01_row_not_normalised.yaml")
    assert phys["region"] == {"startLine": 29, "startColumn": 17} or phys["region"]["startLine"] == 29


def test_sarif_for_circuit_findings_points_into_the_circuit_file(tmp_path):
    path = tmp_path / "c.sarif"
    assert verify(DEFECTS / "base.yaml", "--circuit", DEFECTS / "c05_non_decomposable.json", "--sarif", path) == 1
    log = json.loads(path.read_text())
    assert log["version"] == "2.1.0" and len(log["runs"]) == 1
    for res in log["runs"][0]["results"]:
        assert res["message"]["text"] and res["level"] in ("none", "note", "warning", "error")
        region = res["locations"][0]["physicalLocation"].get("region", {})
        assert all(region[k] >= 1 for k in region)
    res = next(r for r in log["runs"][0]["results"] if r["ruleId"] == "ISW405")
    loc = res["locations"][0]
    assert loc["physicalLocation"]["artifactLocation"]["uri"].endswith("c05_non_decomposable.json")
    assert loc["physicalLocation"]["region"]["startLine"] == 53
    assert {"name": "node 48", "kind": "element"} in loc["logicalLocations"]


def test_reports_are_byte_identical(tmp_path, capsys):
    outs = []
    for k in range(2):
        j, s = tmp_path / f"{k}.xml", tmp_path / f"{k}.sarif"
        verify(DEFECTS / "s07_ambiguous_faults.yaml", "--json", "--junit", j, "--sarif", s)
        outs.append((capsys.readouterr().out, j.read_bytes(), s.read_bytes()))
    assert outs[0] == outs[1]


def test_report_write_failure_is_exit_2_and_leaves_nothing(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert verify(DEFECTS / "base.yaml", "--junit", blocker / "report.xml") == 2
    assert "error[E005]" in capsys.readouterr().err
    assert blocker.read_text() == "x"


def test_json_report_states_methods(capsys):
    assert verify(DEFECTS / "base.yaml", "--json", "--max-joint", "1", "--trials", "3", "--seed", "9") == 0
    report = json.loads(capsys.readouterr().out)
    eq = next(c for c in report["checks"] if c["name"] == "equivalence")
    assert eq["facts"]["method"] == "schwartz-zippel" and eq["facts"]["trials"] == 3 and eq["facts"]["seed"] == 9
    diag = next(c for c in report["checks"] if c["name"] == "diagnosability")
    assert diag["facts"]["exhaustive"] is True and diag["facts"]["ambiguity_groups"] == []


def test_docs_document_every_code():
    from iswhm_dsl.release.tables_check import TablesCheck
    from iswhm_dsl.verify.pipeline import CHECKS

    doc = (ROOT / "docs" / "verify.md").read_text()
    for cls in CHECKS + (TablesCheck,):
        for rule in cls.rules:
            assert f'<a id="{rule.code.lower()}"></a>{rule.code} | {rule.severity} | **{rule.title}.**' in doc, rule.code


def test_missing_circuit_file_is_exit_2(tmp_path, capsys):
    assert verify(DEFECTS / "base.yaml", "--circuit", tmp_path / "nope.json") == 2
    assert "error[E001]" in capsys.readouterr().err


def test_corrupted_circuit_files_never_crash(tmp_path, capsys):
    """Seeded random edits of the base circuit file: always a verdict (exit 0/1) or exit 2, never a traceback."""
    import random

    rng = random.Random(77)
    lines = (DEFECTS / "base.circuit.json").read_text().split("\n")
    tokens = ["-1", "0", "1", "999999", "1e400", '"x"', "null", "[]", "[0]", '"1/0"', '"-1/2"', "3.5", "{}"]
    statuses = set()
    for k in range(40):
        text = list(lines)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(text))
            if rng.random() < 0.5 and text[i].strip().startswith("["):
                parts = text[i].split(",")
                j = rng.randrange(len(parts))
                parts[j] = parts[j].replace(parts[j].strip(" []\""), rng.choice(tokens), 1) if parts[j].strip(" []\"") else parts[j]
                text[i] = ",".join(parts)
            else:
                text[i] = text[i][: rng.randrange(len(text[i]) + 1)]
        path = tmp_path / f"m{k}.json"
        path.write_text("\n".join(text))
        status = verify(DEFECTS / "base.yaml", "--circuit", path, "--json")
        captured = capsys.readouterr()
        assert status in (0, 1, 2) and "Traceback" not in captured.err
        if status in (0, 1):
            json.loads(captured.out)
        statuses.add(status)
    assert 1 in statuses


def test_alarm_verifies(capsys):
    from oracles.networks import pgmpy_network

    assert verify(pgmpy_network("alarm"), "--json") == 0
    report = json.loads(capsys.readouterr().out)
    assert report["totals"]["error"] == 0
    eq = next(c for c in report["checks"] if c["name"] == "equivalence")
    assert eq["facts"]["method"] == "schwartz-zippel" and eq["facts"]["equivalent"] is True
    assert {f["code"] for c in report["checks"] for f in c["findings"] if f["severity"] == "warning"} == {"ISW112"}
