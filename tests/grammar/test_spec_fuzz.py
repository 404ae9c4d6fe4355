"""Fuzzing the YAML front-end and elaborator.

1. Random small networks written as YAML text (in every CPT form) load to exactly the Model the
   test builds directly.
2. Byte-mutated copies of the bundled example specs never raise anything but IswhmError.
Example counts are bounded so the file runs in a few seconds.
"""
from __future__ import annotations

import itertools
import random
import shutil
from fractions import Fraction as F
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

import iswhm_dsl
from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.model import Kind, Model, Variable
from iswhm_dsl.numbers import format_fraction

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "specs" / "examples"
STATE_POOL = ["ok", "bad", "on", "off", "yes", "no", "s0", "s1", "hi", "lo", "x_1", "null0"]


@st.composite
def distributions(draw, card: int):
    weights = draw(st.lists(st.integers(0, 20), min_size=card, max_size=card))
    if sum(weights) == 0:
        weights[0] = 1
    total = sum(weights)
    return tuple(F(w, total) for w in weights)


@st.composite
def networks(draw):
    """(yaml text, expected Model)."""
    n = draw(st.integers(1, 5))
    names = [f"V{i}" for i in range(n)]
    variables: list[Variable] = []
    lines = ["model: fuzz", "variables:"]
    for i, name in enumerate(names):
        card = draw(st.integers(1, 3))
        states = tuple(draw(st.lists(st.sampled_from(STATE_POOL), min_size=card, max_size=card, unique=True)))
        parents = tuple(draw(st.lists(st.sampled_from(names[:i]), max_size=2, unique=True))) if i else ()
        kind = draw(st.sampled_from([None, *Kind]))
        pstates = [next(v for v in variables if v.name == p).states for p in parents]
        configs = list(itertools.product(*pstates))
        rows = [draw(distributions(card)) for _ in configs]
        lines.append(f"  {name}:")
        if kind is not None:
            lines.append(f"    kind: {kind.value.lower() if draw(st.booleans()) else kind.value}")
        lines.append(f"    states: [{', '.join(states)}]")
        if parents:
            lines.append(f"    parents: [{', '.join(parents)}]")

        def row_text(row):
            return "[" + ", ".join(format_fraction(x) for x in row) + "]"

        form = draw(st.sampled_from(["list", "keyed", "default", "star"])) if parents else \
            draw(st.sampled_from(["prior", "list", "default"]))
        if form == "prior":
            lines.append(f"    prior: {row_text(rows[0])}")
        elif form == "list":
            lines.append("    cpt: [" + ", ".join(row_text(r) for r in rows) + "]")
        elif form == "keyed":
            lines.append("    cpt:")
            order = draw(st.permutations(range(len(configs))))
            for j in order:
                lines.append(f'      "{", ".join(configs[j])}": {row_text(rows[j])}')
        elif form == "default":
            # rows equal to the first row are left to `default`
            lines.append("    cpt:")
            for cfg, row in zip(configs, rows):
                if row != rows[0]:
                    lines.append(f'      "{", ".join(cfg)}": {row_text(row)}')
            lines.append(f"      default: {row_text(rows[0])}")
        else:
            # "first, *, ..." covers the rows of the first parent's first state; more specific keys
            # override it where the row differs; every other row has its own key
            first = pstates[0][0]
            star_row = rows[0]
            lines.append("    cpt:")
            lines.append(f'      "{first}{", *" * (len(parents) - 1)}": {row_text(star_row)}')
            for cfg, row in zip(configs, rows):
                if cfg[0] != first or row != star_row:
                    lines.append(f'      "{", ".join(cfg)}": {row_text(row)}')
        variables.append(Variable(name, states, parents, tuple(rows), kind))
    return "\n".join(lines) + "\n", Model(tuple(variables), "fuzz")


@settings(max_examples=120, deadline=None, derandomize=True)
@given(networks())
def test_random_networks_load_to_the_expected_model(case):
    text, expected = case
    model = loader.parse(text, "fuzz.yaml")
    assert model == expected
    assert model.name == "fuzz"


def _mutate(data: bytes, rnd: random.Random) -> bytes:
    buf = bytearray(data)
    for _ in range(rnd.randint(1, 4)):
        op = rnd.random()
        pos = rnd.randrange(len(buf) + 1)
        if op < 0.3 and buf:
            del buf[min(pos, len(buf) - 1)]
        elif op < 0.6:
            buf.insert(pos, rnd.choice(b" \n\t:-[]{},*&!|>'\"#%@`0123456789.eE/abcxyz\xff\x00"))
        elif op < 0.8 and buf:
            buf[min(pos, len(buf) - 1)] = rnd.randrange(256)
        elif buf:
            # duplicate or drop a whole line
            lines = bytes(buf).split(b"\n")
            k = rnd.randrange(len(lines))
            if rnd.random() < 0.5:
                lines.insert(k, lines[k])
            else:
                del lines[k]
            buf = bytearray(b"\n".join(lines))
    return bytes(buf)


def test_mutated_examples_fail_only_with_iswhm_errors(tmp_path):
    shutil.copytree(EXAMPLES, tmp_path / "examples")
    files = sorted((tmp_path / "examples").rglob("*.yaml"))
    assert len(files) >= 3
    rnd = random.Random(20240613)
    outcomes = {"ok": 0, "error": 0}
    for path in files:
        original = path.read_bytes()
        for _ in range(100):
            path.write_bytes(_mutate(original, rnd))
            target = path if "lib" not in path.parts else tmp_path / "examples" / "modules_demo.yaml"
            try:
                iswhm_dsl.load(target)
                outcomes["ok"] += 1
            except IswhmError as exc:
                assert exc.code and exc.diagnostics[0].span is not None, exc
                outcomes["error"] += 1
        path.write_bytes(original)
    assert outcomes["error"] > 0 and outcomes["ok"] > 0


@settings(max_examples=40, deadline=None, derandomize=True)
@given(networks(), st.integers(1, 3), st.booleans())
def test_a_network_wrapped_in_a_module_expands_to_prefixed_copies(case, count, nested):
    """Oracle: the flat network, copied once per instance with every name prefixed."""
    text, flat = case
    body = text.split("variables:\n", 1)[1]
    indented = "".join("    " + line + "\n" for line in body.splitlines())
    spec = "modules:\n  net:\n    variables:\n" + indented
    if nested:
        spec += "  outer:\n    instances:\n      inner: {module: net}\n"
        spec += f"instances:\n  box: {{module: outer, count: {count}}}\n"
        paths = [f"box[{i}].inner" for i in range(count)]
    else:
        spec += f"instances:\n  box: {{module: net, count: {count}}}\n"
        paths = [f"box[{i}]" for i in range(count)]
    model = loader.parse(spec, "wrapped.yaml")
    expected = []
    for path in paths:
        for v in flat:
            expected.append(Variable(f"{path}.{v.name}", v.states, tuple(f"{path}.{p}" for p in v.parents), v.cpt,
                                     v.kind, path))
    assert model == Model(tuple(expected))
    assert [v.instance for v in model] == [v.instance for v in expected]


_VALUES = ["a", None, 0, 1, 2.5, "x == y", [], {}, ["a"], {"a": 1}, "${p}", "lib.motor", "*", "default", "uniform",
           "stuck ok", -1, "1/0", "0.5", "ok", "Cmd_drive", "health", "rule.x", "not (", "${instance}"]


def _paths(tree, path=()):
    """Every node path of a plain YAML tree, root first (explicit stack)."""
    out, stack = [], [(tree, path)]
    while stack:
        node, p = stack.pop()
        out.append(p)
        if isinstance(node, dict):
            stack.extend((v, p + (k,)) for k, v in node.items())
        elif isinstance(node, list):
            stack.extend((v, p + (i,)) for i, v in enumerate(node))
    return out


def _get(tree, path):
    for k in path:
        tree = tree[k]
    return tree


def test_structurally_mutated_examples_fail_only_with_iswhm_errors(tmp_path):
    """Replace, delete, copy or rename random subtrees of the examples (seeded); still no traceback."""
    import copy

    import yaml

    shutil.copytree(EXAMPLES, tmp_path / "examples")
    rnd = random.Random(1234)
    main = tmp_path / "examples" / "modules_demo.yaml"
    seen = {"ok": 0, "error": 0}
    for path in [main, tmp_path / "examples" / "lib" / "sensor_lib.yaml", tmp_path / "examples" / "filesystem.yaml"]:
        text = path.read_text(encoding="utf-8")
        original = yaml.safe_load(text)   # plain Python data; numbers stay numbers when dumped again
        for _ in range(60):
            tree = copy.deepcopy(original)
            for _ in range(rnd.randint(1, 3)):
                paths = _paths(tree)
                if len(paths) < 2:
                    break
                p = rnd.choice(paths[1:])
                parent, key = _get(tree, p[:-1]), p[-1]
                op = rnd.random()
                if op < 0.5:
                    parent[key] = copy.deepcopy(rnd.choice(_VALUES))
                elif op < 0.7 and isinstance(parent, dict):
                    del parent[key]
                elif op < 0.85:
                    parent[key] = copy.deepcopy(_get(tree, rnd.choice(paths)))
                elif isinstance(parent, dict):
                    parent[str(rnd.choice(_VALUES))] = parent.pop(key)
            path.write_text(yaml.safe_dump(tree, sort_keys=False), encoding="utf-8")
            target = main if "lib" in path.parts else path
            try:
                iswhm_dsl.load(target)
                seen["ok"] += 1
            except IswhmError as exc:
                assert exc.diagnostics[0].span is not None, exc
                seen["error"] += 1
        path.write_text(text, encoding="utf-8")
    assert seen["error"] > 0 and seen["ok"] > 0
