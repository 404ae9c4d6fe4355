"""CI artefacts on every outcome (issue 14 §2): `verify --junit/--sarif/--json` write their reports also
when the spec cannot be read, parsed or elaborated, SARIF results carry the region of the variable
they are about, and a strict failure says why. Oracles: the JUnit XSD and the SARIF subset schema in
tests/fixtures/verify_schemas/, and the line numbers of the spec text itself."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from iswhm_dsl.cli import main

ROOT = Path(__file__).resolve().parents[2]
DEFECTS = ROOT / "tests" / "fixtures" / "defects"
SCHEMAS = ROOT / "tests" / "fixtures" / "verify_schemas"


def _validate_junit(path: Path) -> None:
    xmlschema = pytest.importorskip("xmlschema")
    xmlschema.XMLSchema(str(SCHEMAS / "junit.xsd")).validate(str(path))


def _validate_sarif(path: Path) -> dict:
    jsonschema = pytest.importorskip("jsonschema")
    log = json.loads(path.read_text())
    schema = json.loads((SCHEMAS / "sarif-2.1.0-subset.schema.json").read_text())
    jsonschema.validate(log, schema, format_checker=jsonschema.FormatChecker())
    return log


def _typo_spec(tmp_path: Path) -> tuple[Path, int, int]:
    """base.yaml with `state:` for `states:` on one variable; returns (path, line, column) of the typo."""
    text = (DEFECTS / "base.yaml").read_text()
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.strip().startswith("states:"))
    col = lines[k].index("states:") + 1
    lines[k] = lines[k].replace("states:", "state:", 1)
    path = tmp_path / "typo.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path, k + 1, col


@pytest.mark.parametrize("kind", ["typo", "syntax", "missing"])
def test_reports_are_written_when_the_spec_cannot_be_loaded(tmp_path, capsys, kind):
    if kind == "typo":
        spec, line, col = _typo_spec(tmp_path)
        code = "E103"
    elif kind == "syntax":
        spec = tmp_path / "syntax.yaml"
        spec.write_text("model: x\nvariables: [unclosed\n")
        line, col, code = None, None, "E100"
    else:
        spec, line, col, code = tmp_path / "nope.yaml", None, None, "E001"
    junit, sarif = tmp_path / "out" / "v.xml", tmp_path / "out" / "v.sarif"
    (tmp_path / "out").mkdir()
    status = main(["verify", str(spec), "--junit", str(junit), "--sarif", str(sarif), "--json"])
    captured = capsys.readouterr()
    assert status == 2
    assert f"error[{code}]" in captured.err and "Traceback" not in captured.err
    report = json.loads(captured.out)
    assert report["exit_status"] == 2 and report["passed"] is False
    codes = [f["code"] for c in report["checks"] for f in c["findings"]]
    assert code in codes
    _validate_junit(junit)
    assert f'type="{code}"' in junit.read_text() and "<failure" in junit.read_text()
    log = _validate_sarif(sarif)
    results = log["runs"][0]["results"]
    assert [r["ruleId"] for r in results if r["level"] == "error"][0] == code
    assert log["runs"][0]["invocations"][0]["exitCode"] == 2
    if line is not None:
        region = results[0]["locations"][0]["physicalLocation"]["region"]
        assert (region["startLine"], region["startColumn"]) == (line, col)


def test_load_failure_reports_are_byte_identical(tmp_path, capsys):
    spec, _, _ = _typo_spec(tmp_path)
    outs = []
    for k in range(2):
        s, j = tmp_path / f"{k}.sarif", tmp_path / f"{k}.xml"
        assert main(["verify", str(spec), "--sarif", str(s), "--junit", str(j)]) == 2
        outs.append((s.read_bytes(), j.read_bytes()))
    capsys.readouterr()
    assert outs[0] == outs[1]


def test_variable_findings_carry_the_variable_region(tmp_path, capsys):
    """The bounds check reports per health variable without a span: SARIF must still point at it."""
    spec = DEFECTS / "base.yaml"
    sarif = tmp_path / "v.sarif"
    status = main(["verify", str(spec), "--bits", "q31@30", "--sarif", str(sarif)])
    capsys.readouterr()
    assert status in (0, 1)
    log = _validate_sarif(sarif)
    lines = spec.read_text().splitlines()
    about_vars = [r for r in log["runs"][0]["results"]
                  if any(l["kind"] == "variable" for l in r["locations"][0].get("logicalLocations", []))]
    assert about_vars, "expected findings about variables (ISW600 per health output)"
    for r in about_vars:
        name = next(l["name"] for l in r["locations"][0]["logicalLocations"] if l["kind"] == "variable")
        region = r["locations"][0]["physicalLocation"]["region"]
        declared = next(i + 1 for i, line in enumerate(lines) if line.strip().startswith(f"{name}:"))
        assert region["startLine"] == declared, (r["ruleId"], name, region)


def test_strict_failure_says_why(capsys):
    assert main(["verify", str(DEFECTS / "s12_unused_status.yaml"), "--strict"]) == 1
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.startswith("FAILED")
    assert "0 failed" not in last                     # the check failed because of --strict
    assert "strict" in last and "warning" in last
