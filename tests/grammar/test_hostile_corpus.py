"""Every hostile input in :mod:`hostile_corpus` through every spec-reading command, in process.

The property (the oracle is the command's own exit status and output, not the code under test):
exit status 0, 1 or 2; on 1 or 2 a located ``path...: error[CODE]`` (or a verifier finding); no
exception escapes ``cli.main``; every printed character encodes as UTF-8 (a lone surrogate would
crash a real terminal even though pytest's capture accepts it); no run takes more than a few
seconds; and nothing prints text of a file that is not spec source (the environment, /etc/passwd).
Hypothesis then mutates valid files of every format byte-wise and token-wise under the same property.
"""
from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import traceback

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hostile_corpus import BIF_OK, CIRCUITS, CORPUS, NET_OK, OK_YAML, UAI_OK, XML_OK
from iswhm_dsl import cli

SECRET = "hunter2-corpus-secret"
LOCATED = re.compile(r"^\S.*: (error|warning)\[(E|W|ISW)\d+\]", re.M)
FINDING = re.compile(r"error\[ISW\d+\]|\bISW\d{3}\b")
SECONDS = 20


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang()


def run(argv: list[str], cwd) -> tuple[int, str, str]:
    """``iswhm ARGV`` in ``cwd``: (status, stdout, stderr), failing the test on any escaped exception."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.environ["CI_SECRET_TOKEN"] = SECRET
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(SECONDS)
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = cli.main(argv)
            except SystemExit as exc:          # argparse usage errors
                status = exc.code if isinstance(exc.code, int) else 2
    except Hang:
        pytest.fail(f"iswhm {' '.join(argv)} ran longer than {SECONDS} s")
    except Exception:  # noqa: BLE001 - the point of the test
        pytest.fail(f"iswhm {' '.join(argv)} raised:\n{traceback.format_exc()}")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(old)
    return status, out.getvalue(), err.getvalue()


def holds(argv: list[str], cwd) -> int:
    status, out, err = run(argv, cwd)
    both = out + err
    both.encode("utf-8")                       # raises on a lone surrogate: what a terminal would do
    assert status in (0, 1, 2), (argv, status, both)
    assert "Traceback" not in both
    # /proc/self/environ holds the environment the process started with: PATH=... at least
    assert SECRET not in both and "root:x:0:0" not in both and "PATH=/" not in both, both
    if status:
        assert LOCATED.search(err) or FINDING.search(both), (argv, status, both)
    return status


def _make(tmp_path, name, content) -> str:
    if callable(content):
        content(str(tmp_path))
    elif isinstance(content, bytes):
        (tmp_path / name).write_bytes(content)
    else:
        (tmp_path / name).write_text(content, encoding="utf-8", errors="surrogatepass")
    return name


LOADERS = [["check"], ["show"], ["convert", "-o", "out.yaml"], ["convert", "-o", "out.xmlbif"], ["stats"],
           ["query"], ["compile", "-o", "out.ac.json"]]
HEAVY = [["verify", "--bits", "q31", "--quiet"], ["tables", "--target", "q31", "-o", "tables_out"]]


@pytest.mark.parametrize("case", CORPUS, ids=[c[0] for c in CORPUS])
def test_hostile_input_is_refused_or_loaded_never_crashes(tmp_path, case):
    _id, name, content = case
    spec = _make(tmp_path, name, content)
    status = holds(["check", spec], tmp_path)
    for argv in LOADERS[1:]:
        holds([argv[0], spec, *argv[1:]], tmp_path)
    for argv in HEAVY:
        heavy = holds([argv[0], spec, *argv[1:]], tmp_path)
        if status == 2:                        # refused at load: the heavy commands refuse it too (verify
            assert heavy in (1, 2)             # reports a broken model invariant, E200-E210, as a finding: 1)
    if status == 2:
        assert not (tmp_path / "tables_out").exists() and not (tmp_path / "out.yaml").exists()


def test_the_corpus_covers_every_reader():
    assert len(CORPUS) + len(CIRCUITS) >= 60
    assert {name.rsplit(".", 1)[1] for _, name, _ in CORPUS} >= {"yaml", "iswhm", "bif", "net", "xml", "xmlbif", "uai"}


@pytest.mark.parametrize("case", CIRCUITS, ids=[c[0] for c in CIRCUITS])
def test_hostile_circuit_file_is_refused(tmp_path, case):
    _id, content = case
    (tmp_path / "ok.yaml").write_text(OK_YAML)
    (tmp_path / "c.ac.json").write_text(content, encoding="utf-8")
    assert holds(["verify", "ok.yaml", "--bits", "q31", "--quiet", "--circuit", "c.ac.json"], tmp_path) in (1, 2)
    assert holds(["query", "ok.yaml", "--circuit", "c.ac.json"], tmp_path) in (1, 2)


# ---- hypothesis: mutate valid files byte-wise and token-wise ---------------------------------------
SEEDS = [("s.yaml", OK_YAML), ("s.bif", BIF_OK), ("s.net", NET_OK), ("s.xmlbif", XML_OK), ("s.uai", UAI_OK),
         ("s.iswhm", "variable A : STATUS { a, b }\n    prior [0.5, 0.5]\nvariable B : SENSOR { x, y } given A\n"
                     "    cpt {\n        a : 0.9 0.1\n        b : 0.2 0.8\n    }\n")]
TOKENS = ["", "0", "-1", "1e999999", "9" * 5000, "\\ud800", "\\0", "\x00", '"', "'", "{", "}", "[", "]", "(", ")",
          ";", ",", ":", "&x;", "<!DOCTYPE x>", "\u00b2", "\U0001F600", "\n", "\t", "/*", "%", "*a", "&a"]


@st.composite
def mutant(draw):
    name, text = draw(st.sampled_from(SEEDS))
    data = bytearray(text.encode("utf-8"))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["flip", "delete", "insert", "token", "duplicate"]))
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        if op == "flip" and data:
            data[at] = draw(st.integers(0, 255))
        elif op == "delete" and data:
            del data[at:at + draw(st.integers(1, 8))]
        elif op == "insert":
            data[at:at] = bytes([draw(st.integers(0, 255))])
        elif op == "token":
            words = [m.span() for m in re.finditer(rb"[A-Za-z0-9_.]+", bytes(data))]
            if words:
                lo, hi = draw(st.sampled_from(words))
                data[lo:hi] = draw(st.sampled_from(TOKENS)).encode("utf-8", "surrogatepass")
        else:
            lo = draw(st.integers(0, len(data)))
            data[lo:lo] = data[at:at + draw(st.integers(1, 40))]
    return name, bytes(data)


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=mutant())
def test_mutated_valid_files_never_crash(tmp_path, case):
    name, data = case
    (tmp_path / name).write_bytes(data)
    holds(["check", name], tmp_path)
    holds(["show", name], tmp_path)
    holds(["convert", name, "-o", "out.iswhm"], tmp_path)
    holds(["query", name], tmp_path)
