"""Bad specs: each must fail with a stable code at the line (and column) of the offending text.

Each case is a small YAML text with a *marker*: the substring whose position the error must
point at (its ``nth`` occurrence). The expected line/column are computed from the marker, never
copied from the error, so a regression in spans fails here.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

import iswhm_dsl
from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.grammar.elaborate import passes as elab
from iswhm_dsl.grammar import yaml_spec

BAD_DIR = Path(__file__).resolve().parents[1] / "fixtures" / "bad_inputs"


def where(text: str, marker: str, nth: int = 0) -> tuple[int, int]:
    """1-based (line, column) of the ``nth`` occurrence of ``marker`` in ``text``."""
    pos = -1
    for _ in range(nth + 1):
        pos = text.index(marker, pos + 1)
    line = text.count("\n", 0, pos) + 1
    col = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, col


A = """\
variables:
  A:
    states: [on, off]
    prior: [0.5, 0.5]
"""

MOD = """\
modules:
  m:
    params: {p: null, q: 1}
    ports: [src]
    variables:
      x:
        states: [on, off]
        parents: [src]
        cpt: {default: [0.5, 0.5]}
"""

# (id, text, code, marker, nth, check column?, substring the message must contain)
CASES = [
    ("yaml_syntax", A + "  B: {states: [a, b]\n", "E100", None, 0, False, "YAML syntax error"),
    ("yaml_colon", "variables:\n  A:\n    states: on: off\n", "E100", ": off", 0, True, "mapping values"),
    ("yaml_tab", "variables:\n\tA: 1\n", "E100", "\tA", 0, False, "YAML syntax error"),
    ("yaml_control_char", "model: m\x07\n", "E100", "\x07", 0, True, "U+0007"),
    ("yaml_two_documents", A + "---\nmodel: m\n", "E100", "---", 0, True, "single document"),
    ("alias_bomb", "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [" + ", ".join([f"*{p}"] * 10) + "]\n" for p, c in zip("abcdefgh", "bcdefghi")),
     "E101", "&f", 0, True, "alias"),
    ("recursive_alias", "variables: &v\n  A: *v\n", "E101", "\n  A:", 0, False, "recursive alias"),
    # the root mapping is nesting level 1, so the 100th bracket is the first too deep
    ("deep_nesting", "model: m\nx: " + "[" * 200 + "]" * 200 + "\n", "E101", "[", 99, True, "nesting"),
    ("python_tag", "model: !!python/object:os.system ls\n", "E102", "!!python", 0, True, "tag"),
    ("complex_key", "? [a, b]\n: 1\n", "E102", "[a, b]", 0, True, "key"),
    ("not_a_mapping", "- a\n- b\n", "E102", "- a", 0, True, "mapping"),
    ("empty_spec", "# nothing\n", "E104", None, 0, False, "empty"),
    ("bad_version", "iswhm: 2\n" + A, "E102", "2", 0, True, "version"),
    ("duplicate_key", A.replace("    prior:", "    states: [x, y]\n    prior:"), "E105", "states", 1, True,
     "duplicate key 'states'"),
    ("unknown_key_top", "variabels:\n  A: {states: [a], prior: [1]}\n", "E103", "variabels", 0, True,
     "did you mean 'variables'"),
    ("unknown_key_var", A.replace("    prior", "    parens: []\n    prior"), "E103", "parens", 0, True,
     "did you mean 'parents'"),
    ("wrong_type_states", "variables:\n  A:\n    states: on\n    prior: [1]\n", "E102", "on\n", 0, True,
     "must be a list"),
    ("wrong_type_variable", "variables:\n  A: [on, off]\n", "E102", "[on, off]", 0, True, "must be a mapping"),
    ("unknown_kind", A.replace("  A:\n", "  A:\n    kind: HEALT\n"), "E106", "HEALT", 0, True,
     "did you mean 'HEALTH'"),
    ("bad_number", A.replace("[0.5, 0.5]", "[0.5, abc]"), "E107", "abc", 0, True, "not a number"),
    ("quoted_number", A.replace("[0.5, 0.5]", "['0.5', 0.5]"), "E107", "'0.5'", 0, True, "string"),
    ("huge_exponent", A.replace("[0.5, 0.5]", "[1e-999999999, 0.5]"), "E107", "1e-", 0, True, "exponent"),
    ("nan", A.replace("[0.5, 0.5]", "[nan, 0.5]"), "E107", "nan", 0, True, "not a number"),
    ("row_sum", A.replace("[0.5, 0.5]", "[0.5, 0.6]"), "E206", "[0.5, 0.6]", 0, True, "sums to 11/10"),
    ("entry_above_one", A.replace("[0.5, 0.5]", "[1.5, -0.5]"), "E205", "[1.5", 0, True, "outside [0, 1]"),
    ("row_length", A.replace("[0.5, 0.5]", "[0.5, 0.25, 0.25]"), "E204", "[0.5, 0.25", 0, True, "3 entries"),
    ("row_count_list_cpt", A + "  B:\n    states: [x, y]\n    parents: [A]\n    cpt: [[0.5, 0.5]]\n", "E204",
     "B:", 0, True, "1 rows"),
    ("unknown_parent", A + "  B:\n    states: [x, y]\n    parents: [Q]\n    cpt: {default: [1, 0]}\n", "E202",
     "Q", 0, True, "'Q'"),
    ("cycle", "variables:\n  A:\n    states: [a, b]\n    parents: [B]\n    cpt: {default: [1, 0]}\n"
              "  B:\n    states: [a, b]\n    parents: [A]\n    cpt: {default: [1, 0]}\n",
     "E203", None, 0, False, "cycle"),
    ("self_parent", "variables:\n  A:\n    states: [a, b]\n    parents: [A]\n    cpt: {default: [1, 0]}\n",
     "E208", "A:", 0, True, "itself"),
    ("duplicate_state", A.replace("[on, off]", "[on, off, on]"), "E201", "on]", 0, True, "twice"),
    ("duplicate_variable", MOD + A + "  m.x: {states: [a], prior: [1]}\ninstances:\n  m: {module: m, args: {p: 1},"
     " ports: {src: A}}\n", "E200", "x:\n", 0, True, "declared twice"),
    ("prior_on_child", A + "  B:\n    states: [x, y]\n    parents: [A]\n    prior: [0.5, 0.5]\n", "E161",
     "prior", 1, True, "has parents"),
    ("prior_and_cpt", A.replace("    prior: [0.5, 0.5]\n", "    prior: [0.5, 0.5]\n    cpt: [[0.5, 0.5]]\n"),
     "E160", "cpt", 0, True, "both"),
    ("no_distribution", "variables:\n  A:\n    states: [on, off]\n", "E160", "A:", 0, True, "needs one of"),
    ("missing_states", "variables:\n  A:\n    prior: [1]\n", "E104", "A:", 0, True, "'states'"),
    ("cpt_unknown_state", A + "  B:\n    states: [x, y]\n    parents: [A]\n    cpt:\n      \"onn\": [1, 0]\n"
     "      default: [0, 1]\n", "E159", "\"onn\"", 0, True, "did you mean 'on'"),
    ("cpt_arity", A + "  B:\n    states: [x, y]\n    parents: [A]\n    cpt:\n      \"on, off\": [1, 0]\n",
     "E159", "\"on, off\"", 0, True, "names 2 parent state"),
    ("cpt_uncovered", A + "  B:\n    states: [x, y]\n    parents: [A]\n    cpt:\n      \"on\": [1, 0]\n",
     "E159", "cpt:", 0, True, "covers the parent states (off)"),
    ("cpt_overlap", A + "  C: {states: [u, v], prior: [0.5, 0.5]}\n  B:\n    states: [x, y]\n"
     "    parents: [A, C]\n    cpt:\n      \"on, *\": [1, 0]\n      \"*, u\": [0, 1]\n      default: [0.5, 0.5]\n",
     "E159", "\"*, u\"", 0, True, "equally specifically"),
    ("cpt_same_key_twice", A + "  B:\n    states: [x, y]\n    parents: [A]\n    cpt:\n      \"on\": [1, 0]\n"
     "      \" on\": [0, 1]\n      default: [0, 1]\n", "E105", "\" on\"", 0, True, "same key"),
    ("cpt_scalar", A + "  B:\n    states: [x, y]\n    parents: [A]\n    cpt: 0.5\n", "E102", "0.5\n", 0, True,
     "cpt"),
    ("function_bad_state", A + "  B:\n    states: [x, y]\n    parents: [A]\n    function: {on: x, off: z}\n",
     "E159", "z}", 0, True, "not one of its states"),
    ("clamp_not_a_state", A.replace("  A:\n", "  A:\n    clamp: maybe\n"), "E209", "A:", 0, True, "clamp"),
    ("bad_tolerance", "tolerance: lots\n" + A, "E107", "lots", 0, True, "not a number"),
    ("deterministic_not_bool", A.replace("  A:\n", "  A:\n    deterministic: maybe\n"), "E102", "maybe", 0,
     True, "true or false"),
    # ---- modules
    ("unknown_module", A + MOD + "instances:\n  i: {module: mm, args: {p: 1}, ports: {src: A}}\n", "E150", "mm,",
     0, True, "did you mean 'm'"),
    ("missing_arg", A + MOD + "instances:\n  i: {module: m, ports: {src: A}}\n", "E151", "i:", 0, True, "'p'"),
    ("unknown_arg", A + MOD + "instances:\n  i: {module: m, args: {p: 1, r: 2}, ports: {src: A}}\n", "E152",
     "r: 2", 0, True, "no parameter 'r'"),
    ("unbound_port", A + MOD + "instances:\n  i: {module: m, args: {p: 1}}\n", "E153", "i:", 0, True,
     "port 'src'"),
    ("unknown_port", A + MOD + "instances:\n  i: {module: m, args: {p: 1}, ports: {srcc: A}}\n", "E153",
     "srcc", 0, True, "did you mean 'src'"),
    ("port_bound_to_nothing", A + MOD + "instances:\n  i: {module: m, args: {p: 1}, ports: {src: Zz}}\n",
     "E154", "Zz", 0, True, "'Zz'"),
    ("unknown_name_in_module", A + MOD.replace("parents: [src]", "parents: [srx]") +
     "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}}\n", "E154", "srx", 0, True,
     "did you mean 'src'"),
    ("unknown_placeholder", A + MOD.replace("states: [on, off]", "states: [on, '${pp}']") +
     "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}}\n", "E154", "'${pp}'", 0, True,
     "${pp}"),
    ("list_arg_in_text", A + MOD.replace("states: [on, off]", "states: [on, 'o${p}']") +
     "instances:\n  i: {module: m, args: {p: [1, 2]}, ports: {src: A}}\n", "E102", "'o${p}'", 0, True,
     "whole value"),
    ("reserved_param", A + MOD.replace("params: {p: null, q: 1}", "params: {p: null, index: 1}") +
     "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}}\n", "E102", "index", 0, True, "reserved"),
    ("index_without_count", A + MOD.replace("states: [on, off]", "states: [on, 'off${index}']") +
     "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}}\n", "E154", "i: {module", 0, True,
     "${index}"),
    ("module_recursion", "modules:\n  a:\n    instances:\n      x: {module: b}\n  b:\n    instances:\n"
     "      y: {module: a}\ninstances:\n  top: {module: a}\n", "E158", "a}", 0, True, "a -> b -> a"),
    ("bad_count_zero", A + MOD + "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}, count: 0}\n",
     "E163", "0}", 0, True, "whole number"),
    ("bad_count_text", A + MOD + "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}, count: two}\n",
     "E163", "two", 0, True, "whole number"),
    ("bad_count_huge", A + MOD + "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}, count: 99999}\n",
     "E163", "99999", 0, True, "whole number"),
    ("index_out_of_range", A + MOD + "  n:\n    ports: [s]\n    instances:\n      k: {module: m, args: {p: 1}, "
     "ports: {src: s}, count: 2}\n    variables:\n      y:\n        states: [a, b]\n        parents: ['k[2].x']\n"
     "        cpt: {default: [1, 0]}\ninstances:\n  j: {module: n, ports: {s: A}}\n", "E154", "'k[2].x'", 0, True,
     "index below 2"),
    # ---- sensor template
    ("sensor_with_parents", A + "  S:\n    parents: [A]\n    sensor: {reads: A, noise: 0.1}\n", "E162",
     "parents: [A]\n    sensor", 0, True, "sets the parents"),
    ("sensor_noise", A + "  S:\n    sensor: {reads: A, noise: 2}\n", "E162", "2}", 0, True, "outside [0, 1]"),
    ("sensor_reads_unknown", A + "  S:\n    sensor: {reads: Q, noise: 0.1}\n", "E162", "Q,", 0, True, "'Q'"),
    ("sensor_bad_faulty", A + "  H: {states: [ok, bad], prior: [0.9, 0.1]}\n  S:\n    sensor: {reads: A, "
     "health: H, faulty: {bda: uniform}}\n", "E162", "bda", 0, True, "did you mean 'bad'"),
    ("sensor_bad_stuck", A + "  H: {states: [ok, bad], prior: [0.9, 0.1]}\n  S:\n    sensor: {reads: A, "
     "health: H, faulty: {bad: stuck up}}\n", "E162", "stuck up", 0, True, "stuck at 'up'"),
    ("sensor_bad_map", A + "  S:\n    states: [hi, lo]\n    sensor: {reads: A, map: {on: hi, of: lo}}\n", "E162",
     "lo}}", 0, True, "'of'"),
    # ---- flight rules
    ("rule_syntax", A + "rules:\n  r: {then: \"A == on and\"}\n", "E170", "\"A == on and\"", 0, False,
     "end of the condition"),
    ("rule_syntax_col", A + "rules:\n  r:\n    then: A = on\n", "E170", "= on", 0, True, "unexpected character '='"),
    ("rule_syntax_missing_op", A + "rules:\n  r:\n    then: A on\n", "E170", "on\n", 0, True, "'==' or '!='"),
    ("rule_syntax_paren", A + "rules:\n  r:\n    then: \"(A == on\"\n", "E170", "\"\n", 0, True, "')'"),
    ("rule_unknown_variable", A + "rules:\n  r:\n    if: A == on\n    then: B == off\n", "E171", "B == off", 0,
     True, "'B'"),
    ("rule_unknown_state", A + "rules:\n  r:\n    then: A == onn\n", "E171", "onn", 0, True,
     "'onn' is not a state"),
    ("rule_weight_zero", A + "rules:\n  r:\n    then: A == on\n    weight: 0\n", "E172", "0\n", 0, True, "(0, 1]"),
    ("rule_weight_big", A + "rules:\n  r:\n    then: A == on\n    weight: 1.5\n", "E172", "1.5", 0, True,
     "(0, 1]"),
    ("rule_in_module_unknown_variable", A + MOD.replace("cpt: {default: [0.5, 0.5]}\n",
     "cpt: {default: [0.5, 0.5]}\n    rules:\n      r: {if: src == on, then: y == on}\n") +
     "instances:\n  i: {module: m, args: {p: 1}, ports: {src: A}}\n", "E171", "y == on", 0, True, "'y'"),
    ("rule_missing_then", A + "rules:\n  r:\n    if: A == on\n", "E104", "r:\n", 0, True, "'then'"),
    ("rule_unknown_key", A + "rules:\n  r:\n    iff: A == on\n    then: A == on\n", "E103", "iff", 0, True,
     "did you mean 'if'"),
]


def _check(exc: IswhmError, text: str, path: str, code: str, marker, nth: int, check_col: bool, needle: str):
    assert exc.code == code, exc.format()
    assert needle in exc.format(), exc.format()
    span = exc.span
    assert span is not None and span.path == path, exc.format()
    if marker is not None:
        line, col = where(text, marker, nth)
        assert span.line == line, exc.format()
        if check_col:
            assert span.col == col, exc.format()
    else:
        assert span.line >= 1, exc.format()


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(case, tmp_path):
    name, text, code, marker, nth, check_col, needle = case
    path = tmp_path / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(path)
    _check(info.value, text, str(path), code, marker, nth, check_col, needle)


def test_enough_distinct_cases():
    assert len({c[0] for c in CASES}) == len(CASES) >= 25
    assert len({c[2] for c in CASES}) >= 30


def test_cycle_message_names_the_cycle(tmp_path):
    text = dict((c[0], c[1]) for c in CASES)["cycle"]
    with pytest.raises(IswhmError) as info:
        loader.parse(text, "c.yaml")
    assert "A -> B -> A" in str(info.value) or "B -> A -> B" in str(info.value)
    assert info.value.span.line in (where(text, "A:")[0], where(text, "B:")[0])


def test_yaml_syntax_error_has_caret_context():
    text = "variables:\n  A:\n    states: on: off\n"
    with pytest.raises(IswhmError) as info:
        yaml_spec.parse_doc(text, "s.yaml")
    msg = info.value.diagnostics[0].message
    assert "    states: on: off\n" in msg
    assert msg.rstrip().endswith("^")
    caret_col = msg.rstrip().split("\n")[-1].index("^") - 4 + 1
    assert caret_col == info.value.span.col


# ---- file-based cases: imports --------------------------------------------------------------------
def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(textwrap.dedent(text), encoding="utf-8")


def test_import_not_found(tmp_path):
    _write(tmp_path, {"main.yaml": "import:\n  lib: nothere/lib.yaml\n" + A})
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "main.yaml")
    assert info.value.code == "E155"
    assert (info.value.span.line, info.value.span.col) == (2, 8)


def test_import_cycle_shows_the_chain(tmp_path):
    _write(tmp_path, {"a.yaml": "import:\n  b: b.yaml\n" + A,
                      "b.yaml": "import:\n  c: sub/c.yaml\nmodules: {}\n",
                      "sub/c.yaml": "import:\n  a: ../a.yaml\n"})
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "a.yaml")
    err = info.value
    assert err.code == "E156"
    assert "a.yaml -> b.yaml -> sub/c.yaml -> a.yaml" in str(err)
    assert err.span.path == str(tmp_path / "sub" / "c.yaml")
    assert (err.span.line, err.span.col) == (2, 6)


def test_import_depth_limit(tmp_path):
    n = elab.MAX_IMPORT_DEPTH + 2
    files = {f"f{i}.yaml": f"import:\n  nxt: f{i + 1}.yaml\n" for i in range(n)}
    files[f"f{n}.yaml"] = "modules: {}\n"
    _write(tmp_path, files)
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "f0.yaml")
    assert info.value.code == "E157"
    assert info.value.span.line == 2


def test_import_bad_extension(tmp_path):
    _write(tmp_path, {"main.yaml": "import:\n  lib: lib.txt\n" + A, "lib.txt": "modules: {}\n"})
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "main.yaml")
    assert info.value.code == "E155" and info.value.span.line == 2


def test_error_inside_imported_file_points_into_that_file(tmp_path):
    _write(tmp_path, {"main.yaml": "import:\n  lib: lib.yaml\n" + A +
                      "instances:\n  i: {module: lib.m, ports: {src: A}}\n",
                      "lib.yaml": "modules:\n  m:\n    ports: [src]\n    variables:\n      x:\n"
                                  "        states: [a, b]\n        parents: [src]\n"
                                  "        cpt: {default: [0.5, 0.6]}\n"})
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "main.yaml")
    assert info.value.code == "E206"
    assert info.value.span.path == str(tmp_path / "lib.yaml")
    assert info.value.span.line == 8


def test_imported_module_unknown(tmp_path):
    _write(tmp_path, {"main.yaml": "import:\n  lib: lib.yaml\n" + A + "instances:\n  i: {module: lib.mm}\n",
                      "lib.yaml": "modules:\n  m: {variables: {}}\n"})
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "main.yaml")
    assert info.value.code == "E150" and "did you mean 'm'" in str(info.value)


def test_module_recursion_across_files(tmp_path):
    _write(tmp_path, {"main.yaml": "import:\n  lib: lib.yaml\ninstances:\n  i: {module: lib.a}\n",
                      "lib.yaml": "import:\n  me: lib.yaml\nmodules:\n  a:\n    instances:\n      j: {module: b}\n"
                                  "  b:\n    instances:\n      k: {module: a}\n"})
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "main.yaml")
    assert info.value.code in ("E156", "E158")  # lib.yaml imports itself: refused first as an import cycle
    _write(tmp_path, {"lib.yaml": "modules:\n  a:\n    instances:\n      j: {module: b}\n"
                                  "  b:\n    instances:\n      k: {module: a}\n"})
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(tmp_path / "main.yaml")
    assert info.value.code == "E158"
    assert "lib.yaml:a -> lib.yaml:b -> lib.yaml:a" in str(info.value)


# ---- the corpus of bad files on disk ---------------------------------------------------------------
def _corpus():
    out = []
    for path in sorted(BAD_DIR.glob("*.yaml")):
        first = path.read_text(encoding="utf-8").split("\n", 1)[0]
        # first line: "# expect: E159 line 7"
        parts = first.split()
        out.append((path, parts[2], int(parts[4])))
    return out


@pytest.mark.parametrize("path,code,line", _corpus(), ids=lambda x: x.name if isinstance(x, Path) else None)
def test_bad_file_corpus(path, code, line):
    with pytest.raises(IswhmError) as info:
        iswhm_dsl.load(path)
    assert info.value.code == code, info.value.format()
    assert info.value.span.line == line, info.value.format()


def test_explosive_expansion_is_refused_before_it_is_done():
    text = ("modules:\n  leaf:\n    variables:\n      h: {states: [a, b], prior: [0.5, 0.5]}\n"
            "  mid:\n    instances:\n      l: {module: leaf, count: 4096}\n"
            "instances:\n  top: {module: mid, count: 4096}\n")
    job = elab.Elaborator("x.yaml", loader.read_doc)
    with pytest.raises(IswhmError) as info:
        job.run(yaml_spec.parse_doc(text, "x.yaml"))
    assert info.value.code == "E163" and info.value.span.line == 9
    assert job.pending == []  # refused from the size estimate, before expanding anything


def test_self_recursive_module_with_many_instances_is_reported_quickly():
    text = ("modules:\n  a:\n    instances:\n" + "".join(f"      x{i}: {{module: a}}\n" for i in range(6)) +
            "instances:\n  top: {module: a}\n")
    with pytest.raises(IswhmError) as info:
        loader.parse(text, "r.yaml")
    assert info.value.code == "E158" and "a -> a" in str(info.value)
    assert info.value.span.line == 4
