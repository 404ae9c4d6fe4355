"""The command line (issue 14 §4): one exit status per kind of error, --json on check/show/compile,
--version, `show --dot -` printing only DOT, scenario files given to check. Oracles: the loaded Model
(variables, states, parents), the pyproject version, and the DOT text written to a file."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from iswhm_dsl.cli import main
from iswhm_dsl.loader import load

ROOT = Path(__file__).resolve().parents[2]
ROVER = ROOT / "specs" / "rover" / "rover.yaml"
FILESYSTEM = ROOT / "specs" / "examples" / "filesystem.yaml"

MISSING_PARENT = """\
model: m
variables:
  A:
    states: [a, b]
    parents: [Nope]
    cpt: {a: [0.5, 0.5], b: [0.5, 0.5]}
"""

KEY_TYPO = """\
model: m
variables:
  A:
    state: [a, b]
    prior: [0.5, 0.5]
"""

BAD_SUM = """\
model: m
variables:
  A:
    states: [a, b]
    prior: [0.5, 0.4]
"""


def run(capsys, *argv) -> tuple[int, str, str]:
    status = main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.mark.parametrize("text,code", [(MISSING_PARENT, "E202"), (KEY_TYPO, "E103"), (BAD_SUM, "E206")])
@pytest.mark.parametrize("command", [["check"], ["show"], ["compile", "-o", "{tmp}/x.ac.json"], ["stats"]])
def test_bad_input_is_exit_2_in_every_command(tmp_path, capsys, text, code, command):
    spec = tmp_path / "m.yaml"
    spec.write_text(text)
    argv = [command[0], str(spec)] + [a.format(tmp=tmp_path) for a in command[1:]]
    status, _, err = run(capsys, *argv)
    assert status == 2, (command, code)
    assert re.search(rf"m\.yaml:\d+:\d+: error\[{code}\]", err), err
    assert "Traceback" not in err


def test_check_json_lists_every_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(MISSING_PARENT)
    status, out, _ = run(capsys, "check", ROVER, bad, "--json")
    assert status == 2
    doc = json.loads(out)
    assert doc["format"] == "iswhm-check/1" and doc["exit_status"] == 2
    ok, broken = doc["files"]
    assert ok["path"] == str(ROVER) and ok["status"] == "ok" and ok["variables"] == len(load(ROVER))
    assert broken["status"] == "invalid" and broken["diagnostics"][0]["code"] == "E202"
    assert broken["diagnostics"][0]["line"] == 5


def test_show_json_matches_the_model(capsys):
    status, out, _ = run(capsys, "show", FILESYSTEM, "--json")
    assert status == 0
    doc = json.loads(out)
    model = load(FILESYSTEM)
    assert [v["name"] for v in doc["variables"]] == model.names
    for entry, var in zip(doc["variables"], model.variables):
        assert entry["states"] == list(var.states) and entry["parents"] == list(var.parents)
        assert entry["kind"] == var.kind.name


def test_compile_json_reports_the_written_circuit(tmp_path, capsys):
    from iswhm_dsl.ac import serialize

    target = tmp_path / "fs.ac.json"
    status, out, _ = run(capsys, "compile", FILESYSTEM, "-o", target, "--json")
    assert status == 0
    doc = json.loads(out)
    circuit = serialize.from_json(target.read_text())
    assert doc["written"] == [str(target)]
    assert doc["nodes"] == len(circuit.op)


def test_version_matches_pyproject(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    version = re.search(r'^version = "([^"]+)"', (ROOT / "pyproject.toml").read_text(), re.M).group(1)
    assert capsys.readouterr().out.strip() == f"iswhm {version}"


def test_show_dot_to_stdout_prints_only_dot(tmp_path, capsys):
    target = tmp_path / "a.dot"
    run(capsys, "show", ROVER, "--dot", target)
    status, out, _ = run(capsys, "show", ROVER, "--dot", "-")
    assert status == 0 and out == target.read_text()


@pytest.mark.parametrize("path", ["specs/scenarios/nominal.yaml", "specs/rover/cases/nominal.yaml"])
def test_check_on_a_scenario_or_case_says_what_it_is(capsys, path):
    status, _, err = run(capsys, "check", ROOT / path)
    assert status == 2
    assert "error[E011]" in err and "unknown key" not in err
    assert "simulate" in err or "iswhm test" in err


def test_iswhm_hints_use_iswhm_syntax(tmp_path, capsys):
    (tmp_path / "lib.iswhm").write_text("iswhm 1\nmodule motor(side = null) {\n"
                                        "    variable health : HEALTH { ok, bad } prior [0.9, 0.1]\n}\n")
    top = tmp_path / "top.iswhm"
    top.write_text('iswhm 1\nmodel top\nimport "lib.iswhm" as lib\ninstance L = lib.motor()\n')
    status, _, err = run(capsys, "check", top)
    assert status == 2 and "error[E151]" in err
    assert "args:" not in err and "(side = ...)" in err


def test_index_outside_count_says_add_count(tmp_path, capsys):
    (tmp_path / "lib.yaml").write_text(
        "iswhm: 1\nmodules:\n  m:\n    variables:\n"
        "      h: {kind: HEALTH, states: [ok, bad], prior: [0.9, 0.1]}\n"
        "      s: {kind: SENSOR, states: [lo, hi], parents: [h], description: \"unit ${index}\",\n"
        "          cpt: {ok: [0.9, 0.1], bad: [0.2, 0.8]}}\n")
    top = tmp_path / "top.yaml"
    top.write_text("iswhm: 1\nmodel: top\nimport:\n  lib: lib.yaml\ninstances:\n  a:\n    module: lib.m\n")
    status, _, err = run(capsys, "check", top)
    assert status == 2 and "error[E154]" in err and "count" in err and "params" not in err
    # located at the instance that lacks count (top.yaml, line 6: "  a:"), naming where the module uses it
    assert f"{top}:6:" in err and "lib.yaml:6:" in err


def test_convert_json_names_the_output_and_its_losses(tmp_path, capsys):
    target = tmp_path / "rover.bif"
    status, out, _ = run(capsys, "convert", ROVER, "-o", target, "--json")
    doc = json.loads(out)
    assert status == 0 and doc["output"] == str(target) and target.exists()
    assert doc["variables"] == len(load(target)) == len(load(ROVER))


def test_demo_json_lists_every_bundled_spec(capsys):
    from iswhm_dsl.commands.demo import find_specs_dir, model_specs

    status, out, _ = run(capsys, "demo", "--no-scenarios", "--json")
    doc = json.loads(out)
    assert status == 0 == doc["exit_status"] and doc["format"] == "iswhm-demo/1"
    paths = model_specs(find_specs_dir(None))
    assert [s["path"] for s in doc["specs"]] == [str(p) for p in paths]
    for entry, path in zip(doc["specs"], paths):
        assert entry["ok"] and entry["variables"] == len(load(path))


def test_unbound_port_hint_in_iswhm_syntax(tmp_path, capsys):
    spec = tmp_path / "a.iswhm"
    spec.write_text("module m() ports (src) {\n    variable x : SENSOR { on, off } given src cpt {\n"
                    "        default : [0.5, 0.5]\n    }\n}\nvariable A : HEALTH { on, off } prior [0.5, 0.5]\n"
                    "instance i = m()\n")
    status, _, err = run(capsys, "check", spec)
    assert status == 2 and "error[E153]" in err
    assert "ports (src = <variable>)" in err and "ports: {" not in err
