"""``iswhm check``, ``show`` and ``convert`` run in-process: exit codes, outputs, DOT structure, round trips."""
from __future__ import annotations

import gzip
import re
from fractions import Fraction
from pathlib import Path

import pytest

from iswhm_dsl.cli import main
from iswhm_dsl.loader import FORMATS, load
from iswhm_dsl.model import Kind, Model, Variable
from iswhm_dsl.describe.dot import to_dot

ROOT = Path(__file__).resolve().parents[2]
ROVER = ROOT / "specs" / "rover" / "rover.yaml"

VALID = """\
model: tiny
variables:
  H:
    kind: HEALTH
    states: [ok, bad]
    prior: [0.9, 0.1]
  S:
    kind: SENSOR
    states: [ok, alarm]
    parents: [H]
    cpt:
      ok: [0.95, 0.05]
      bad: [0.2, 0.8]
"""

BAD_SUM = """\
model: bad
variables:
  A:
    states: [a, b]
    prior: [0.5, 0.4]
"""

WITHIN_TOLERANCE = """\
model: rounded
tolerance: 1e-9
variables:
  A:
    states: [a, b]
    prior: [0.3333333333, 0.6666666666]
"""

BAD_SYNTAX = "model: x\nvariables: [\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    status = main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    texts = {"valid.yaml": VALID, "bad_sum.yaml": BAD_SUM, "rounded.yaml": WITHIN_TOLERANCE,
             "syntax.yaml": BAD_SYNTAX}
    out = {}
    for name, text in texts.items():
        (tmp_path / name).write_text(text)
        out[name] = tmp_path / name
    return out


# ---- check ------------------------------------------------------------------------------------

def test_check_valid_files_exit_0_with_variable_counts(capsys, files):
    status, out, err = run(capsys, "check", ROVER, files["valid.yaml"])
    assert status == 0
    assert out.splitlines() == [f"ok {ROVER}: {len(load(ROVER))} variables",
                                f"ok {files['valid.yaml']}: 2 variables"]
    assert err == ""


def test_check_prints_warnings_and_still_succeeds(capsys, files):
    status, out, err = run(capsys, "check", files["rounded.yaml"])
    assert status == 0
    assert "warning[W211]" in err and str(files["rounded.yaml"]) in err
    assert out.startswith(f"ok {files['rounded.yaml']}: 1 variables")


def test_check_invariant_violation_exits_2_and_locates_the_row(capsys, files):
    status, out, err = run(capsys, "check", files["bad_sum.yaml"])
    assert status == 2              # bad input is 2 in every command; 1 is a failed verification
    assert re.search(rf"{re.escape(str(files['bad_sum.yaml']))}:5:\d+: error\[E206\]", err)
    assert out.startswith(f"invalid {files['bad_sum.yaml']}: 1 error")


def test_check_invalid_bif_is_also_exit_2(capsys, tmp_path):
    path = tmp_path / "bad.bif"
    path.write_text("network x {\n}\nvariable A {\n  type discrete [ 2 ] { a, b };\n}\n"
                    "probability ( A ) {\n  table 0.5, 0.4;\n}\n")
    status, _, err = run(capsys, "check", path)
    assert status == 2 and "error[E206]" in err


@pytest.mark.parametrize("name, code", [("syntax.yaml", "E100"), ("missing.yaml", "E001"),
                                        ("model.txt", "E003")])
def test_check_unreadable_input_exits_2(capsys, files, tmp_path, name, code):
    path = files.get(name, tmp_path / name)
    if name == "model.txt":
        path.write_text(VALID)
    status, out, err = run(capsys, "check", path)
    assert status == 2
    assert f"error[{code}]" in err and "Traceback" not in err
    assert out.startswith(f"error {path}: cannot be loaded")


def test_check_status_is_the_worst_of_all_files(capsys, files, tmp_path):
    assert run(capsys, "check", files["valid.yaml"], files["valid.yaml"])[0] == 0
    assert run(capsys, "check", files["valid.yaml"], files["bad_sum.yaml"])[0] == 2
    status, out, _ = run(capsys, "check", files["bad_sum.yaml"], tmp_path / "missing.yaml", files["valid.yaml"])
    assert status == 2
    assert [line.split()[0] for line in out.splitlines()] == ["invalid", "error", "ok"]


def test_check_usage_errors_exit_2_and_help_documents_status(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["check"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["check", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "exit status" in text and "E2xx" in text and "syntax" in text


# ---- show: the table ------------------------------------------------------------------------

def parse_table(text: str) -> tuple[dict[str, list[list[str]]], dict[str, list[str]]]:
    """Sections of the show report: kind -> rows of cells; instance path -> variable names;
    "flight rules" -> [[name, text]]."""
    sections: dict[str, list[list[str]]] = {}
    instances: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines():
        header = re.fullmatch(r"(CMD|SENSOR|HEALTH|STATUS|BEHAVIOR|\(no kind\)|flight rules|module instances)"
                              r" \((\d+)\)", line)
        if header:
            current = header.group(1)
            sections[current] = []
            assert current != "flight rules" or int(header.group(2)) > 0
            continue
        if not line.startswith("  ") or current is None:
            continue
        if current == "flight rules":
            sections[current].append(line.strip().split(": ", 1))
        elif current == "module instances":
            path, names = line.strip().split(": ", 1)
            instances[path] = names.split(", ")
        else:
            cells = re.split(r"\s{2,}", line.strip())
            if cells[0] != "name":
                sections[current].append(cells)
    return sections, instances


def test_show_groups_every_variable_under_its_kind(capsys):
    model = load(ROVER)
    status, out, _ = run(capsys, "show", ROVER)
    assert status == 0
    sections, instances = parse_table(out)
    for kind in Kind:
        expected = [v for v in model.variables if v.kind is kind]
        rows = sections.get(kind.value, [])
        assert [r[0] for r in rows] == [v.name for v in expected]
        for row, var in zip(rows, expected):
            assert row[1] == ", ".join(var.states)
            assert row[2] == (", ".join(var.parents) or "-")
            assert row[3].startswith(f"{len(var.cpt)}x{var.card}")
            assert row[4] == (var.instance or "-")
    assert instances == model.instances
    rules = {v.name: v.attrs["rule"] for v in model.of_kind(Kind.BEHAVIOR)}
    assert [name for name, _ in sections["flight rules"]] == list(rules)
    for name, text in sections["flight rules"]:
        assert text.startswith(f"if {rules[name]['if']} then {rules[name]['then']} (weight ")


def test_show_invalid_spec_exits_2_without_writing_dot(capsys, files, tmp_path):
    dot = tmp_path / "keep.dot"
    dot.write_text("precious")
    status, _, err = run(capsys, "show", files["bad_sum.yaml"], "--dot", dot)
    assert status == 2 and "E206" in err
    assert dot.read_text() == "precious"


# ---- show: DOT ------------------------------------------------------------------------------

TOKEN = re.compile(r'\s*(?:(?P<str>"(?:[^"\\]|\\.)*")|(?P<arrow>->)|(?P<punct>[{}\[\];,=])|(?P<id>[A-Za-z0-9_.#]+))')


def tokens(text: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = TOKEN.match(text, pos)
        assert m, f"bad DOT at {text[pos:pos + 40]!r}"
        kind = m.lastgroup
        value = m.group(kind)
        if kind == "str":
            body, chars, i = value[1:-1], [], 0
            while i < len(body):
                if body[i] == "\\" and i + 1 < len(body) and body[i + 1] in '"\\':
                    chars.append(body[i + 1])
                    i += 2
                else:
                    chars.append(body[i])
                    i += 1
            value, kind = "".join(chars), "id"
        out.append((kind, value))
        pos = m.end()
    return out


def parse_dot(text: str) -> dict:
    """A small DOT reader for what to_dot writes: nodes with attributes and cluster, edges, clusters."""
    toks = tokens(text)
    assert toks[0] == ("id", "digraph") and toks[2] == ("punct", "{")
    i, stack = 3, []
    nodes, edges, clusters = {}, [], []

    def attrs(i: int) -> tuple[dict, int]:
        assert toks[i] == ("punct", "[")
        i += 1
        out = {}
        while toks[i] != ("punct", "]"):
            key, eq, val = toks[i], toks[i + 1], toks[i + 2]
            assert eq == ("punct", "=") and key[0] == val[0] == "id"
            out[key[1]] = val[1]
            i += 3
            if toks[i] == ("punct", ","):
                i += 1
        return out, i + 1

    while True:
        kind, value = toks[i]
        if (kind, value) == ("punct", "}"):
            if not stack:
                assert i == len(toks) - 1, "text after the closing brace"
                break
            stack.pop()
            i += 1
        elif value == "subgraph" and kind == "id":
            stack.append(toks[i + 1][1])
            clusters.append(tuple(stack))
            assert toks[i + 2] == ("punct", "{")
            i += 3
        elif value in ("graph", "node", "edge") and toks[i + 1] == ("punct", "["):
            _, i = attrs(i + 1)
            assert toks[i] == ("punct", ";")
            i += 1
        elif toks[i + 1] == ("punct", "="):  # cluster attribute statement
            i += 3
            assert toks[i] == ("punct", ";")
            i += 1
        elif toks[i + 1] == ("arrow", "->"):
            edges.append((value, toks[i + 2][1]))
            assert toks[i + 3] == ("punct", ";")
            i += 4
        else:
            assert kind == "id"
            node_attrs, i = attrs(i + 1)
            assert toks[i] == ("punct", ";")
            i += 1
            assert value not in nodes, f"node {value!r} declared twice"
            nodes[value] = (node_attrs, tuple(stack))
    return {"name": toks[1][1], "nodes": nodes, "edges": edges, "clusters": clusters}


SHAPES = {Kind.CMD: "box", Kind.SENSOR: "ellipse", Kind.HEALTH: "octagon", Kind.STATUS: "ellipse",
          Kind.BEHAVIOR: "diamond"}


def test_show_dot_has_every_node_edge_and_cluster(capsys, tmp_path):
    model = load(ROVER)
    target = tmp_path / "out" / "rover.dot"
    status, out, _ = run(capsys, "show", ROVER, "--dot", target)
    assert status == 0 and f"wrote {target}" in out
    graph = parse_dot(target.read_text())
    assert graph["name"] == model.name
    assert list(graph["nodes"]) == [v.name for v in model.variables if v.instance] + \
        [v.name for v in model.variables if not v.instance]
    for var in model.variables:
        node_attrs, cluster = graph["nodes"][var.name]
        assert node_attrs["shape"] == SHAPES[var.kind]
        assert (node_attrs.get("peripheries") == "2") == (var.kind is Kind.SENSOR)
        assert node_attrs["label"].split("\\n")[0] == var.name
        assert cluster == ((f"cluster_{var.instance}",) if var.instance else ())
    assert graph["edges"] == [(p, v.name) for v in model.variables for p in v.parents]
    assert sorted(c[-1] for c in graph["clusters"]) == sorted(f"cluster_{p}" for p in model.instances)
    assert '"acc[0].health" [shape=octagon' in target.read_text()


def test_show_dot_is_deterministic_and_can_go_to_stdout(capsys, tmp_path):
    a, b = tmp_path / "a.dot", tmp_path / "b.dot"
    run(capsys, "show", ROVER, "--dot", a)
    run(capsys, "show", ROVER, "--dot", b)
    assert a.read_bytes() == b.read_bytes()
    status, out, _ = run(capsys, "show", ROVER, "--dot", "-")
    assert status == 0 and out.endswith(a.read_text())


def test_dot_quotes_awkward_names_and_nests_clusters():
    half = (Fraction(1, 2), Fraction(1, 2))
    model = Model((
        Variable('we"ird', ("x", "y"), (), (half,), Kind.HEALTH, instance="outer.in[0]"),
        Variable("back\\slash", ("x", "y"), ('we"ird',), (half, half), Kind.SENSOR, instance="outer"),
        Variable("plain", ("x", "y"), ("back\\slash",), (half, half), None),
    ), name='my "net"').check()
    graph = parse_dot(to_dot(model))
    assert graph["name"] == 'my "net"'
    assert graph["nodes"]['we"ird'][1] == ("cluster_outer", "cluster_outer.in[0]")
    assert graph["nodes"]["back\\slash"][1] == ("cluster_outer",)
    assert graph["nodes"]["plain"][0]["style"] == "dashed"
    assert graph["edges"] == [('we"ird', "back\\slash"), ("back\\slash", "plain")]


# ---- convert --------------------------------------------------------------------------------

def test_convert_round_trip_yaml_bif_yaml_keeps_the_model(capsys, tmp_path):
    original = load(ROVER)
    bif, back = tmp_path / "rover.bif", tmp_path / "rover_again.yaml"
    assert run(capsys, "convert", ROVER, "-o", bif)[0] == 0
    assert run(capsys, "convert", bif, "-o", back)[0] == 0
    again = load(back)
    assert again == original  # names, kinds, states, parents, exact CPTs, instances, clamps
    assert [v.instance for v in again] == [v.instance for v in original]
    assert [v.clamp for v in again] == [v.clamp for v in original]


@pytest.mark.parametrize("ext", [".iswhm", ".net", ".xmlbif", ".yaml"])
def test_convert_through_every_named_format_keeps_the_model(capsys, tmp_path, ext):
    target = tmp_path / f"rover{ext}"
    status, out, _ = run(capsys, "convert", ROVER, "-o", target)
    assert status == 0 and out.startswith(f"wrote {target}")
    assert load(target) == load(ROVER)


def test_convert_to_uai_keeps_structure_and_numbers(capsys, tmp_path):
    """UAI has no names or kinds: the variables come back as var_<i> with the same states count,
    parents (by position) and exact CPTs."""
    original, target = load(ROVER), tmp_path / "rover.uai"
    assert run(capsys, "convert", ROVER, "-o", target)[0] == 0
    back = load(target)
    position = {v.name: i for i, v in enumerate(original)}
    assert len(back) == len(original)
    for a, b in zip(original, back):
        assert b.card == a.card and b.cpt == a.cpt
        assert [back.index(p) for p in b.parents] == [position[p] for p in a.parents]


def test_convert_gz_output_is_compressed_and_reproducible(capsys, tmp_path):
    a, b = tmp_path / "a.net.gz", tmp_path / "b.net.gz"
    run(capsys, "convert", ROVER, "-o", a)
    run(capsys, "convert", ROVER, "-o", b)
    assert a.read_bytes()[:2] == b"\x1f\x8b" and a.read_bytes() == b.read_bytes()
    assert "potential" in gzip.decompress(a.read_bytes()).decode()
    assert load(a) == load(ROVER)


def test_convert_refuses_unknown_and_read_only_formats(capsys, tmp_path, monkeypatch):
    status, _, err = run(capsys, "convert", ROVER, "-o", tmp_path / "out.txt")
    assert status == 2 and "error[E003]" in err and not (tmp_path / "out.txt").exists()
    # a registered format whose module can read but has no writer
    monkeypatch.setitem(FORMATS, ".ro", "iswhm_dsl.errors")
    status, _, err = run(capsys, "convert", ROVER, "-o", tmp_path / "out.ro")
    assert status == 2 and "error[E003]" in err and "can be read but not written" in err
    assert not (tmp_path / "out.ro").exists()


def test_convert_failure_never_clobbers_the_output(capsys, files, tmp_path):
    out = tmp_path / "keep.bif"
    out.write_text("precious")
    for bad in (files["bad_sum.yaml"], files["syntax.yaml"], tmp_path / "missing.yaml"):
        status, _, err = run(capsys, "convert", bad, "-o", out)
        assert status == 2 and "Traceback" not in err
        assert out.read_text() == "precious"
    assert list(tmp_path.glob(".keep.bif.*")) == []  # no temporary left behind
