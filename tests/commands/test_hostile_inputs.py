"""Hostile spec inputs through the real CLI, in a subprocess with a timeout and a memory limit.

Each input must be refused with exit status 2, a located ``error[CODE]`` diagnostic on stderr and no
traceback; nothing may hang or leak text of a file that is not spec source. The oracle is the
subprocess' own exit status and output, never the code under test.
"""
from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SECRET = "hunter2-s3cr3t-do-not-print"


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))


def iswhm(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               CI_SECRET_TOKEN=SECRET)
    return subprocess.run([sys.executable, "-m", "iswhm_dsl", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout, preexec_fn=_limit_memory)


def refused(proc: subprocess.CompletedProcess, code: str, path: str | None = None) -> None:
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert f"error[{code}]" in proc.stderr, proc.stderr
    first = next(line for line in proc.stderr.splitlines() if f"error[{code}]" in line)
    if path is not None:
        assert first.startswith(path + ":"), first
    assert SECRET not in proc.stderr + proc.stdout


MODULE = """\
modules:
  m:
    variables:
      x:
        states: [on, off]
        prior: [0.5, 0.5]
instances:
  i:
    module: m
    count: {count}
"""


def test_integer_over_4300_digits_is_refused(tmp_path):
    (tmp_path / "big.yaml").write_text(MODULE.format(count="9" * 5000))
    refused(iswhm("check", "big.yaml", cwd=tmp_path), "E163", "big.yaml:10")


@pytest.mark.parametrize("name,text,code", [
    ("digits.bif", "network n {}\nvariable A { type discrete [ %s ] { a, b }; }\n" % ("9" * 5000), "E301"),
    ("digits.uai", "BAYES\n%s\n" % ("9" * 5000), "E304"),
    ("superscript.yaml", MODULE.format(count="\u00b2"), "E163"),
])
def test_other_huge_or_odd_integers_are_refused(tmp_path, name, text, code):
    (tmp_path / name).write_text(text, encoding="utf-8")
    refused(iswhm("check", name, cwd=tmp_path), code, name)


SURROGATE_YAML = 'variables:\n  A:\n    states: ["\\ud800", "off"]\n    prior: [0.5, 0.5]\n'


@pytest.mark.parametrize("command", ["check", "show"])
def test_lone_surrogate_state_is_refused_in_yaml(tmp_path, command):
    (tmp_path / "s.yaml").write_text(SURROGATE_YAML)
    refused(iswhm(command, "s.yaml", cwd=tmp_path), "E108", "s.yaml:3")


@pytest.mark.parametrize("text,line", [
    ('variable A : STATUS { "\\ud800", off }\n    prior [0.5, 0.5]\n', 1),
    ('description "a\\0b"\nvariable A : STATUS { a, off }\n    prior [0.5, 0.5]\n', 1),
    ('variable A : STATUS { a, off }\n    description "x\\u0007"\n    prior [0.5, 0.5]\n', 2),
])
def test_lone_surrogate_and_nul_escapes_are_e111_in_iswhm(tmp_path, text, line):
    (tmp_path / "s.iswhm").write_text(text)
    refused(iswhm("check", "s.iswhm", cwd=tmp_path), "E111", f"s.iswhm:{line}")


def test_nul_in_a_yaml_description_is_refused(tmp_path):
    (tmp_path / "n.yaml").write_text('description: "a\\0b"\nvariables:\n  A: {states: [a, b], prior: [0.5, 0.5]}\n')
    refused(iswhm("check", "n.yaml", cwd=tmp_path), "E108", "n.yaml:1")


@pytest.mark.parametrize("name,text", [("empty.bif", ""), ("empty.yaml", "variables: {}\n")])
@pytest.mark.parametrize("command", [["verify", "--bits", "q31"], ["tables", "--target", "q31", "-o", "out"]])
def test_empty_model_is_refused(tmp_path, name, text, command):
    (tmp_path / name).write_text(text)
    proc = iswhm(command[0], name, *command[1:], cwd=tmp_path)
    refused(proc, "E212", name)
    assert not (tmp_path / "out").exists()


def _import_spec(target: str) -> str:
    return f"import:\n  lib: {target}\nvariables:\n  A: {{states: [a, b], prior: [0.5, 0.5]}}\n"


def test_import_through_symlink_to_proc_environ_leaks_nothing(tmp_path):
    (tmp_path / "lib.yaml").symlink_to("/proc/self/environ")
    (tmp_path / "s.yaml").write_text(_import_spec("lib.yaml"))
    refused(iswhm("check", "s.yaml", cwd=tmp_path), "E155", "s.yaml:2")
    proc = iswhm("check", "--allow-outside-imports", "s.yaml", cwd=tmp_path)
    refused(proc, "E155", "s.yaml:2")          # allowed outside, but still not spec source


def test_imports_stay_inside_the_spec_tree_unless_allowed(tmp_path):
    spec_dir, other = tmp_path / "specs", tmp_path / "other"
    spec_dir.mkdir(), other.mkdir()
    (other / "lib.yaml").write_text(MODULE.split("instances:")[0])
    (spec_dir / "s.yaml").write_text(_import_spec("../other/lib.yaml"))
    (spec_dir / "link.yaml").symlink_to(other / "lib.yaml")
    (spec_dir / "t.yaml").write_text(_import_spec("link.yaml"))
    for spec in ("s.yaml", "t.yaml"):
        refused(iswhm("check", spec, cwd=spec_dir), "E155", spec + ":2")
    for command in ("check", "show"):
        proc = iswhm(command, "--allow-outside-imports", "s.yaml", cwd=spec_dir)
        assert proc.returncode == 0, proc.stderr


def test_hugin_string_data_is_not_a_number(tmp_path):
    (tmp_path / "s.net").write_text('net {}\nnode A { states = ("a" "b"); }\npotential (A) { data = ("0.5" "0.5"); }\n')
    refused(iswhm("check", "s.net", cwd=tmp_path), "E310", "s.net:3")


@pytest.mark.parametrize("src,text,out", [
    ("nul.bif", "network n {}\nvariable A { type discrete [ 2 ] { a\x00x, b }; }\n"
                "probability ( A ) { table 0.5, 0.5; }\n", "o.xmlbif"),
    ("empty.bif", "", "o.uai"),
])
def test_convert_never_writes_what_cannot_be_read_back(tmp_path, src, text, out):
    (tmp_path / src).write_text(text)
    proc = iswhm("convert", src, "-o", out, cwd=tmp_path)
    assert proc.returncode == 2 and "error[" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / out).exists()


@pytest.mark.parametrize("args", [["verify", "ok.yaml", "--bits", "q31", "--circuit", "fifo.ac.json"],
                                  ["compile", "fifo.yaml", "-o", "x.ac.json"],
                                  ["convert", "fifo.bif", "-o", "x.yaml"],
                                  ["query", "ok.yaml", "--circuit", "fifo.ac.json"]])
def test_fifo_inputs_are_refused_without_blocking(tmp_path, args):
    (tmp_path / "ok.yaml").write_text("variables:\n  A: {states: [a, b], prior: [0.5, 0.5]}\n")
    for name in ("fifo.ac.json", "fifo.yaml", "fifo.bif"):
        os.mkfifo(tmp_path / name)
    start = time.monotonic()
    proc = iswhm(*args, cwd=tmp_path, timeout=60)
    assert time.monotonic() - start < 60
    refused(proc, "E001")
    assert "fifo" in proc.stderr


def _grid_bif(n: int) -> str:
    out = ["network grid {}"] + [f"variable v{i}_{j} {{ type discrete [ 2 ] {{ a, b }}; }}"
                                 for i in range(n) for j in range(n)]
    for i in range(n):
        for j in range(n):
            ps = ([f"v{i}_{j - 1}"] if j else []) + ([f"v{i - 1}_{j}"] if i else [])
            out.append(f"probability ( v{i}_{j} | {', '.join(ps)} ) {{ default 0.3, 0.7; }}" if ps
                       else f"probability ( v{i}_{j} ) {{ table 0.5, 0.5; }}")
    return "\n".join(out) + "\n"


def test_size_guard_refuses_a_60x60_grid_fast_naming_the_spec(tmp_path):
    from iswhm_dsl.ac.compiler import compile_circuit
    from iswhm_dsl.errors import CircuitError
    from iswhm_dsl.loader import load

    (tmp_path / "grid.bif").write_text(_grid_bif(60))
    model = load(tmp_path / "grid.bif")
    start = time.process_time()
    with pytest.raises(CircuitError) as info:
        compile_circuit(model, max_edges=50_000_000)
    assert time.process_time() - start < 2.0            # CPU seconds: the load of others does not count
    assert info.value.code == "E401" and str(info.value).startswith(str(tmp_path / "grid.bif") + ":")
    refused(iswhm("compile", "grid.bif", "-o", "g.ac.json", cwd=tmp_path), "E401", "grid.bif")
    assert not (tmp_path / "g.ac.json").exists()


def test_size_guard_lets_a_small_grid_compile(tmp_path):
    from iswhm_dsl.ac.compiler import compile_circuit
    from iswhm_dsl.loader import load

    (tmp_path / "grid.bif").write_text(_grid_bif(4))
    assert compile_circuit(load(tmp_path / "grid.bif"), max_edges=50_000_000).n_edges > 0
