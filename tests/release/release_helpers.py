"""Helpers of the release tests: the pump spec with preprocessing, running `verify --tables`, re-hashing a certificate."""
from __future__ import annotations

import json
from pathlib import Path

from oracles.networks import ROOT
from iswhm_dsl.cli import main
from iswhm_dsl.codegen import certificate

BASE = ROOT / "tests" / "fixtures" / "defects" / "base.yaml"
GEN = ["--target", "q31", "--bits", "29", "--target-error", "0.001", "--bounds-search", "16"]


def with_preprocessing(text: str) -> str:
    """The pump spec with an evidence mapping on Sensor_current (so a release ships pump_preprocess.c/.h)."""
    i = text.index("  Sensor_current:")
    j = text.index("    parents:", i)
    return text[:j] + "    evidence: {signal: pump.current, window: {avg: 4}, thresholds: [500]}\n" + text[j:]


def verify_tables(spec: Path, directory: Path, capsys, *extra: str) -> tuple[int, list[dict]]:
    status = main(["verify", str(spec), "--tables", str(directory), "--json", *extra])
    out = capsys.readouterr().out
    report = json.loads(out) if out.strip() else {"checks": []}
    return status, [f for c in report["checks"] if c["name"] == "tables" for f in c["findings"]]


def codes(findings) -> set[str]:
    return {f["code"] for f in findings}


def rehash(path, doc) -> None:
    """What an attacker does after editing: recompute sha256 over the canonical JSON (no key needed)."""
    body = {k: v for k, v in doc.items() if k != "certificate_sha256"}
    body["certificate_sha256"] = certificate.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")))
    path.write_text(json.dumps(body, sort_keys=True, indent=1) + "\n")


def edit_cert(d, fn) -> None:
    path = d / "pump.cert.json"
    doc = json.loads(path.read_text())
    fn(doc)
    rehash(path, doc)
