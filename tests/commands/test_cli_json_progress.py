"""--json on tables and simulate, and the progress line: on stderr only when it is a terminal, never
with --quiet / --json. Oracles: the files written (names, the certificate's target), report.json."""
from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from iswhm_dsl.cli import main
from iswhm_dsl.commands.progress import Progress

ROOT = Path(__file__).resolve().parents[2]
FILESYSTEM = ROOT / "specs" / "examples" / "filesystem.yaml"


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_is_silent_off_a_terminal_and_when_quiet():
    plain, tty, quiet = io.StringIO(), Tty(), Tty()
    for stream, q in ((plain, False), (tty, False), (quiet, True)):
        p = Progress("verify", quiet=q, stream=stream)
        p("equivalence")
        p.done()
    assert plain.getvalue() == "" and quiet.getvalue() == ""
    assert "iswhm verify: equivalence" in tty.getvalue() and tty.getvalue().endswith("\r\x1b[K")


def test_verify_progress_never_reaches_a_pipe(capsys):
    assert main(["verify", str(ROOT / "tests" / "fixtures" / "defects" / "base.yaml")]) == 0
    assert capsys.readouterr().err == ""           # pytest's capture is not a terminal


def test_tables_json_reports_what_it_wrote(tmp_path, capsys):
    out = tmp_path / "tables"
    status = main(["tables", str(FILESYSTEM), "--target", "q31", "-o", str(out), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert status == 0 == doc["exit_status"]
    assert doc["written"] == sorted(p.name for p in out.iterdir())
    cert = json.loads((out / "filesystem.cert.json").read_text())
    assert doc["target"] in json.dumps(cert) and doc["model"] == "filesystem"
    assert doc["worst_bound"] <= doc["target_error"]


def test_simulate_json_is_the_report(tmp_path, capsys):
    out = tmp_path / "sim"
    status = main(["simulate", str(ROOT / "specs" / "scenarios" / "nominal.yaml"), "-o", str(out), "--json",
                   "--target", "q31"])
    printed = capsys.readouterr().out
    assert status in (0, 1)
    assert json.loads(printed) == json.loads((out / "report.json").read_text())


@pytest.mark.parametrize("quiet", [False, True])
def test_campaign_quiet_silences_even_a_forced_progress_line(capsys, quiet):
    argv = ["campaign", "--runs", "1", "--seed", "0", "--progress", "--json", "--target", "q31"]
    main(argv + (["--quiet"] if quiet else []))
    err = capsys.readouterr().err
    assert ("campaign: 1/1 runs" in err) is (not quiet)
