"""The defect corpus (tests/fixtures/defects/manifest.yaml): each defect is caught with its code and location,
and the clean base spec with its clean circuit passes even under --strict."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from iswhm_dsl.cli import main

HERE = Path(__file__).resolve().parents[1] / "fixtures" / "defects"
MANIFEST = yaml.safe_load((HERE / "manifest.yaml").read_text())["defects"]


def run_json(args: list[str], capsys) -> tuple[int, dict]:
    status = main(["verify", *args, "--json"])
    out = capsys.readouterr().out
    return status, json.loads(out)


def entry_id(entry: dict) -> str:
    return f"{entry.get('circuit') or entry['spec']}:{entry['code']}" + ("+" + "".join(entry["args"]) if entry.get("args") else "")


def test_corpus_is_big_enough():
    files = {e.get("circuit") or e["spec"] for e in MANIFEST}
    assert len(files) >= 20
    for f in files:
        assert (HERE / f).is_file(), f


@pytest.mark.parametrize("entry", MANIFEST, ids=entry_id)
def test_defect_is_caught_with_code_and_location(entry, capsys):
    args = [str(HERE / entry["spec"]), "--strict", *entry.get("args", [])]
    if entry.get("circuit"):
        args += ["--circuit", str(HERE / entry["circuit"])]
    status, report = run_json(args, capsys)
    assert status == 1
    found = [f for c in report["checks"] for f in c["findings"] if f["code"] == entry["code"]]
    assert found, f"{entry['code']} not reported; got {[f['code'] for c in report['checks'] for f in c['findings']]}"

    def matches(f: dict) -> bool:
        loc = f["location"]
        for key in ("line", "variable", "node", "row"):
            if key in entry and loc.get(key) != entry[key]:
                return False
        return True

    assert any(matches(f) for f in found), [f["location"] for f in found]
    if "line" in entry:
        want = entry.get("circuit") or entry["spec"]
        assert any(matches(f) and f["location"].get("path", "").endswith(want) for f in found) or \
            any(matches(f) and f["location"].get("path", "").endswith(entry["spec"]) for f in found)


def test_clean_base_passes_strict(capsys):
    status, report = run_json([str(HERE / "base.yaml"), "--strict", "--circuit", str(HERE / "base.circuit.json")],
                              capsys)
    assert status == 0, [f for c in report["checks"] for f in c["findings"] if f["severity"] != "note"]
    assert [c["status"] for c in report["checks"]] == ["passed"] * 5
    status, report = run_json([str(HERE / "base.yaml"), "--strict", "--max-joint", "1"], capsys)
    assert status == 0
    assert report["checks"][3]["facts"]["method"] == "schwartz-zippel"
