"""Safe reads and all-or-nothing writes (iswhm_dsl/io.py): hostile paths are refused before a byte is
read, outputs replace earlier ones in one step, and a killed writer leaves the old or the new output."""
from __future__ import annotations

import gzip
import os
import signal
import subprocess
import sys
import time

import pytest

from iswhm_dsl.errors import IswhmError, SpecError
from iswhm_dsl.io import atomic_write, atomic_write_dir, atomic_write_files, read_text


def code(exc) -> str:
    return exc.value.diagnostics[0].code


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_a_symlink_to_a_device_is_refused_before_reading(tmp_path, device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    link = tmp_path / "spec.yaml"
    link.symlink_to(device)
    with pytest.raises(SpecError) as exc:
        read_text(link)
    assert code(exc) == "E001" and "regular file" in str(exc.value)


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "spec.yaml"
    os.mkfifo(fifo)
    with pytest.raises(SpecError) as exc:
        read_text(fifo)
    assert code(exc) == "E001"


def test_a_directory_and_a_missing_file_are_located_errors(tmp_path):
    with pytest.raises(SpecError) as exc:
        read_text(tmp_path)
    assert code(exc) == "E001" and "directory" in str(exc.value)
    with pytest.raises(SpecError) as exc:
        read_text(tmp_path / "nope.yaml")
    assert code(exc) == "E001"


def test_the_limit_counts_bytes_read_and_gzip_expansion(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_bytes(b"x" * 1001)
    with pytest.raises(SpecError) as exc:
        read_text(big, limit=1000)
    assert code(exc) == "E002"
    bomb = tmp_path / "bomb.bif.gz"
    bomb.write_bytes(gzip.compress(b"\0" * 5_000_000))
    assert bomb.stat().st_size < 10_000
    with pytest.raises(SpecError) as exc:
        read_text(bomb, limit=1_000_000)
    assert code(exc) == "E002"
    assert read_text(big, limit=2000) == "x" * 1001


def test_bad_utf8_is_located(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_bytes(b"model: m\nname: \xff\n")
    with pytest.raises(SpecError) as exc:
        read_text(p)
    d = exc.value.diagnostics[0]
    assert d.code == "E004" and (d.span.line, d.span.col) == (2, 7)


def test_outputs_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write(tmp_path / "a.txt", "x")
        atomic_write_dir(tmp_path / "out", {"m.cert.json": "{}", "m.c": "int x;\n"})
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "out" / "m.c").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o750


def test_a_directory_output_is_replaced_whole(tmp_path):
    out = tmp_path / "tables"
    atomic_write_dir(out, {"m.cert.json": "1", "old_only.c": "old"})
    atomic_write_dir(out, {"m.cert.json": "2", "new.c": "new"})
    assert sorted(os.listdir(out)) == ["m.cert.json", "new.c"]
    assert (out / "m.cert.json").read_text() == "2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tables"]      # no stage or old dir left


def test_a_failed_write_leaves_the_old_directory_and_nothing_else(tmp_path):
    out = tmp_path / "tables"
    atomic_write_dir(out, {"m.cert.json": "1", "m.c": "old"})
    with pytest.raises(IswhmError) as exc:
        atomic_write_dir(out, {"m.cert.json": "2", "../escape.c": "x"})
    assert code(exc) == "E005"
    assert (out / "m.c").read_text() == "old" and (out / "m.cert.json").read_text() == "1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tables"]


def test_a_directory_holding_other_files_is_not_replaced(tmp_path):
    out = tmp_path / "build"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "sub").mkdir()
    with pytest.raises(IswhmError) as exc:
        atomic_write_dir(out, {"m.cert.json": "{}"})
    assert code(exc) == "E005" and "notes.txt" in str(exc.value)
    assert (out / "notes.txt").read_text() == "mine"


def test_a_destination_that_is_a_file_or_a_symlink_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("keep")
    with pytest.raises(IswhmError):
        atomic_write_dir(f, {"a": "b"})
    assert f.read_text() == "keep"
    real = tmp_path / "real"
    atomic_write_dir(real, {"m.cert.json": "{}"})
    link = tmp_path / "link"
    link.symlink_to(real)
    with pytest.raises(IswhmError):
        atomic_write_dir(link, {"m.cert.json": "[]"})
    assert (real / "m.cert.json").read_text() == "{}"


def test_several_files_are_checked_before_any_is_replaced(tmp_path):
    (tmp_path / "x.ac").mkdir()
    (tmp_path / "x.lmap").write_text("old")
    with pytest.raises(IswhmError):
        atomic_write_files({tmp_path / "x.lmap": "new", tmp_path / "x.ac": "new"})
    assert (tmp_path / "x.lmap").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.ac", "x.lmap"]


WRITER = """
import sys
from iswhm_dsl.io import atomic_write_dir
out, tag = sys.argv[1], sys.argv[2]
files = {"m.cert.json": tag, **{f"f{i:03d}.c": tag * 2000 for i in range(200)}}
while True:
    atomic_write_dir(out, files)
"""


def test_kill_9_at_any_moment_leaves_a_complete_old_or_new_directory(tmp_path):
    out = tmp_path / "tables"
    atomic_write_dir(out, {"m.cert.json": "A", **{f"f{i:03d}.c": "A" * 2000 for i in range(200)}})
    for k in range(12):
        tag = "BC"[k % 2]
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(out), tag])
        time.sleep(0.25 + 0.037 * k)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        names = sorted(os.listdir(out))
        assert names == ["f%03d.c" % i for i in range(200)] + ["m.cert.json"]
        stamp = (out / "m.cert.json").read_text()
        assert all((out / n).read_text() == stamp * 2000 for n in names if n.endswith(".c")), k
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "tables"]
    for name in leftovers:                    # a killed run leaves its stage (or the old copy) ...
        assert name.startswith(".tables.") and name.endswith((".new", ".old")), leftovers
    atomic_write_dir(out, {"m.cert.json": "D"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tables"]     # ... which the next run removes
