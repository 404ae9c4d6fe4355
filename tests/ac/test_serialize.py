"""Circuit files: JSON round trip and byte identity, located errors on bad input, ACE's .ac/.lmap pair."""
from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
from pathlib import Path

import pytest

from oracles.compile_oracles import exact_value
from iswhm_dsl.ac.circuit import Op
from iswhm_dsl.ac.compiler import compile_circuit
from iswhm_dsl.ac.serialize import circuit_arrays_equal, from_json, to_json, write_ace
from iswhm_dsl.errors import CircuitError
from test_compiler import darwiche_model


def sample():
    from oracles.compile_oracles import chain

    return chain(("A", ("t", "f"), (), [("0.3", "0.7")]),
                 ("B", ("x", "y", "z"), ("A",), [("0.1", "0.2", "0.7"), ("1/3", "1/3", "1/3")]),
                 ("C", ("t", "f"), ("A", "B"), [("0.1", "0.9"), ("0.3", "0.7"), ("0", "1"), ("0.25", "0.75"),
                                               ("1", "0"), ("0.125", "0.875")]))


def test_round_trip_is_exact_and_byte_identical():
    c = compile_circuit(sample())
    text = to_json(c)
    back = from_json(text, "c.ac.json")
    assert circuit_arrays_equal(c, back)
    assert to_json(back) == text
    assert '"1/3"' in text and json.loads(text)["format"] == "iswhm-ac/1"
    assert exact_value(back, {1: 2}) == exact_value(c, {1: 2})


def test_max_circuits_round_trip():
    model = darwiche_model()
    c = compile_circuit(model, max_vars=["A"])
    back = from_json(to_json(c))
    assert Op.MAX in set(back.op.tolist()) and circuit_arrays_equal(c, back)


def mutate(edit) -> str:
    doc = json.loads(to_json(compile_circuit(darwiche_model())))
    edit(doc)
    return json.dumps(doc)


@pytest.mark.parametrize("text, code, where", [
    ('{"format": "iswhm-ac/1", "nodes": [', "E402", "c.json:1:"),
    ('[1, 2]', "E403", "$.format"),
    ('{"format": "iswhm-ac/2"}', "E403", "$.format"),
    (mutate(lambda d: d.pop("variables")), "E404", "$.variables"),
    (mutate(lambda d: d.__setitem__("root", "27")), "E404", "$.root"),
    (mutate(lambda d: d["variables"][1].__setitem__("states", [])), "E404", "$.variables[1]"),
    (mutate(lambda d: d["nodes"].__setitem__(3, ["?", 1])), "E405", "$.nodes[3]"),
    (mutate(lambda d: d["nodes"].__setitem__(13, ["*", 4, 13])), "E406", "$.nodes[13]"),
    (mutate(lambda d: d["nodes"].__setitem__(13, ["+"])), "E405", "$.nodes[13]"),
    (mutate(lambda d: d["nodes"][7].__setitem__(1, "0.3.1")), "E407", "$.nodes[7]"),
    (mutate(lambda d: d["nodes"][7].__setitem__(1, "-1/2")), "E407", "$.nodes[7]"),
    (mutate(lambda d: d["nodes"][7].__setitem__(2, [[0, 0]])), "E407", "$.nodes[7]"),
    (mutate(lambda d: d["nodes"][7].__setitem__(2, [[9, 0, 0]])), "E407", "$.nodes[7]"),
    (mutate(lambda d: d["nodes"].__setitem__(1, ["I", 0, 0])), "E408", "$.nodes[1]"),
    (mutate(lambda d: d["nodes"].__setitem__(1, ["I", 0, 5])), "E408", "$.nodes[1]"),
    (mutate(lambda d: d["nodes"].__setitem__(1, ["P", "1/2", []])), "E408", "A=f"),
    (mutate(lambda d: d.__setitem__("root", 99)), "E409", "$.root"),
    (mutate(lambda d: d.__setitem__("order", ["Q"])), "E409", "$.order"),
    ('{"format": "iswhm-ac/1", "x": NaN}', "E402", "c.json"),
])
def test_malformed_files_raise_located_errors(text, code, where):
    with pytest.raises(CircuitError) as info:
        from_json(text, "c.json")
    assert info.value.code == code
    assert where in str(info.value)


def read_ace(ac: str, lmap: str):
    """A reader written from ACE's format description (and compiled-knowledge's parser rules)."""
    literals, weights, rvs = {}, {}, {}
    for line in lmap.splitlines():
        if not line or (line[0] == "c" and not line.startswith("cc")):
            continue
        f = line.split("$")
        assert f[0] == "cc"
        if f[1] == "V":
            rvs[f[2]] = int(f[3])
            assert len(f) == 4 + int(f[3])
        elif f[1] == "I":
            literals[int(f[2])] = (f[5], int(f[6]))
            weights[int(f[2])] = float(f[3])
        elif f[1] == "C":
            assert len(f) >= 6
            weights[int(f[2])] = float(f[3])
        else:
            assert f[1] in {"K", "S", "N", "v"}
    lines = ac.splitlines()
    head = lines[0].split()
    assert head[0] == "nnf" and int(head[1]) == len(lines) - 1
    nodes, edges = [], 0
    for line in lines[1:]:
        f = line.split()
        if f[0] == "l":
            assert len(f) == 2
            nodes.append(("l", int(f[1])))
        else:
            assert f[0] in "*+" and int(f[1]) == len(f) - 2
            kids = [int(x) for x in f[2:]]
            assert all(0 <= k < len(nodes) for k in kids)
            edges += len(kids)
            nodes.append((f[0], kids))
    assert edges == int(head[2])
    return nodes, literals, weights, rvs


def eval_ace(nodes, literals, weights, evidence):
    vals = []
    for kind, arg in nodes:
        if kind == "l":
            if arg in literals:
                var, state = literals[arg]
                vals.append(0.0 if var in evidence and evidence[var] != state else 1.0)
            else:
                vals.append(weights[arg])
        elif kind == "+":
            vals.append(sum(vals[k] for k in arg))
        else:
            p = 1.0
            for k in arg:
                p *= vals[k]
            vals.append(p)
    return vals[-1]


def test_ace_files_evaluate_like_the_circuit():
    model = sample()
    c = compile_circuit(model)
    ac, lmap = write_ace(c)
    nodes, literals, weights, rvs = read_ace(ac, lmap)
    assert rvs == {"A": 2, "B": 3, "C": 2}
    assert len(literals) == sum(len(s) for s in c.var_states)
    rng = random.Random(3)
    for _ in range(20):
        e = {v: rng.randrange(len(c.var_states[v])) for v in rng.sample(range(3), rng.randint(0, 3))}
        named = {c.var_names[v]: s for v, s in e.items()}
        assert eval_ace(nodes, literals, weights, named) == pytest.approx(float(exact_value(c, e)), abs=1e-15)
    assert write_ace(c) == (ac, lmap)


def test_ace_refuses_max_nodes_and_unwritable_names():
    with pytest.raises(CircuitError) as info:
        write_ace(compile_circuit(darwiche_model(), max_vars=["A"]))
    assert info.value.code == "E414"
    from oracles.compile_oracles import chain

    odd = chain(("cost$", ("t", "f"), (), [("0.5", "0.5")]))
    with pytest.raises(CircuitError) as info:
        write_ace(compile_circuit(odd))
    assert info.value.code == "E413"


def ck_python() -> str | None:
    """A Python with compiled-knowledge installed (it needs Python >= 3.12): $ISWHM_CK_PYTHON."""
    exe = os.environ.get("ISWHM_CK_PYTHON")
    return exe if exe and shutil.which(exe) else None


CK_READER = r"""
import json, sys
import numpy as np
from ck.in_out.parse_ace_lmap import read_lmap
from ck.in_out.parse_ace_nnf import read_nnf_with_literal_map
from ck.circuit_compiler.interpret_compiler import compile_circuit
from ck.program.program import Program
ac, lmap, cases = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
with open(lmap) as f:
    lm = read_lmap(f, node_names=cases["names"])
with open(ac) as f:
    top, slots, _ = read_nnf_with_literal_map(f, lm, check_header=True)
prog = Program(compile_circuit(top))
out = []
for case in cases["cases"]:
    x = np.ones(prog.number_of_vars)
    for ind, slot in slots.items():
        if str(ind.rv_idx) in case and case[str(ind.rv_idx)] != ind.state_idx:
            x[slot] = 0.0
    out.append(float(prog(*x)))
print(json.dumps({"ops": top.circuit.number_of_op_nodes, "values": out}))
"""


@pytest.mark.skipif(ck_python() is None, reason="set ISWHM_CK_PYTHON to a Python with compiled-knowledge")
def test_compiled_knowledge_reads_our_ace_files(tmp_path: Path):
    model = sample()
    c = compile_circuit(model)
    ac, lmap = write_ace(c)
    (tmp_path / "m.ac").write_text(ac)
    (tmp_path / "m.lmap").write_text(lmap)
    rng = random.Random(5)
    cases = [{v: rng.randrange(len(c.var_states[v])) for v in rng.sample(range(3), rng.randint(0, 3))}
             for _ in range(10)]
    arg = json.dumps({"names": list(c.var_names), "cases": [{str(k): v for k, v in e.items()} for e in cases]})
    run = subprocess.run([ck_python(), "-c", CK_READER, str(tmp_path / "m.ac"), str(tmp_path / "m.lmap"), arg],
                         capture_output=True, text=True, check=True)
    got = json.loads(run.stdout)
    assert got["ops"] == c.stats()["ops"]
    for e, value in zip(cases, got["values"]):
        assert value == pytest.approx(float(exact_value(c, e)), abs=1e-15)
