"""Machine output: the whole report as deterministic JSON (sorted keys, stable finding order)."""
from __future__ import annotations

import json

from iswhm_dsl.verify.pipeline import Report

FORMAT = "iswhm-verify/1"


def _plain(x):
    """Facts may hold tuples, sets or numpy scalars: make them JSON values deterministically."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (set, frozenset)):
        return sorted(_plain(v) for v in x)
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        return x.item()
    return x


def to_dict(report: Report, timings: bool = False) -> dict:
    checks = []
    for r in report.results:
        entry = {"name": r.name, "title": r.title, "status": r.status, "reason": r.reason,
                 "findings": [f.to_dict() for f in r.findings], "facts": _plain(r.facts)}
        if timings:
            entry["seconds"] = round(r.seconds, 4)
        checks.append(entry)
    return {"format": FORMAT, "spec": report.spec, "circuit": report.circuit, "strict": report.strict,
            "passed": report.passed, "exit_status": report.exit_status, "totals": report.totals(),
            "checks": checks}


def render(report: Report, timings: bool = False) -> str:
    return json.dumps(to_dict(report, timings), indent=1, sort_keys=True, ensure_ascii=False) + "\n"
