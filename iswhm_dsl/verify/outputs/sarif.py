"""SARIF 2.1.0: every rule of every check as a reportingDescriptor, every finding as a result.

Results point at the spec (``region`` with 1-based startLine/startColumn) when the finding has a
span, else at the artefact (circuit file) or, failing that, at the spec's first line, so code-scanning
viewers always show them; variables and circuit nodes are added as logical locations.
"""
from __future__ import annotations

import json
import os
from pathlib import PurePath

from iswhm_dsl import __version__
from iswhm_dsl.verify.findings import Finding
from iswhm_dsl.verify.pipeline import Report

SCHEMA = "https://json.schemastore.org/sarif-2.1.0.json"


def _uri(path: str) -> str:
    """A URI reference for a path: relative paths stay relative (forward slashes), absolute ones file://."""
    if os.path.isabs(path):
        return PurePath(path).as_uri()
    return PurePath(path).as_posix().replace(" ", "%20")


def _location(f: Finding, spec: str) -> dict:
    loc = f.location
    if loc.span is not None and loc.span.path and not loc.span.path.startswith("<"):
        phys = {"artifactLocation": {"uri": _uri(loc.span.path)}}
        if loc.span.line > 0:
            region = {"startLine": loc.span.line, "startColumn": max(loc.span.col, 1)}
            if loc.span.end_line >= loc.span.line and loc.span.end_line > 0:
                region["endLine"] = loc.span.end_line
                if loc.span.end_col > 0 and (loc.span.end_line > loc.span.line or loc.span.end_col > region["startColumn"]):
                    region["endColumn"] = loc.span.end_col
            phys["region"] = region
    elif loc.file and not loc.file.startswith("<"):
        phys = {"artifactLocation": {"uri": _uri(loc.file)}}
    else:
        phys = {"artifactLocation": {"uri": _uri(spec)}, "region": {"startLine": 1, "startColumn": 1}}
    out: dict = {"physicalLocation": phys}
    logical = []
    if loc.variable is not None:
        logical.append({"name": loc.variable, "kind": "variable"})
    if loc.node is not None:
        logical.append({"name": f"node {loc.node}", "kind": "element"})
    if loc.row is not None:
        logical.append({"name": f"{loc.variable or ''} CPT row {loc.row}".strip(), "kind": "element"})
    if loc.table_row is not None:
        logical.append({"name": f"row {loc.table_row}", "kind": "element"})
    if logical:
        out["logicalLocations"] = logical
    return out


def _doc_of(code: str) -> str:
    """Verifier rules are documented in docs/verify.md; input errors (E0xx-E7xx) in docs/spec-format.md."""
    return f"docs/verify.md#{code.lower()}" if code.startswith("ISW") else "docs/spec-format.md#error-codes"


def to_dict(report: Report) -> dict:
    rules, index = [], {}
    for r in report.results:
        for rule in r.rules:
            if rule.code in index:
                continue
            index[rule.code] = len(rules)
            rules.append({"id": rule.code, "name": rule.title,
                          "shortDescription": {"text": rule.title},
                          "fullDescription": {"text": rule.help},
                          "help": {"text": f"{rule.help} See {_doc_of(rule.code)}."},
                          "defaultConfiguration": {"level": rule.severity},
                          "properties": {"check": r.name}})
    results = []
    for f in report.findings:
        res = {"ruleId": f.code, "ruleIndex": index[f.code] if f.code in index else -1,
               "level": "error" if report.failing(f) else f.severity,
               "message": {"text": f.message + (f" (hint: {f.hint})" if f.hint else "")},
               "locations": [_location(f, report.spec)]}
        if res["ruleIndex"] < 0:
            del res["ruleIndex"]
        results.append(res)
    skipped = [{"level": "note", "message": {"text": f"check {r.name} skipped: {r.reason}"}}
               for r in report.results if r.status == "skipped"]
    run = {"tool": {"driver": {"name": "iswhm verify", "version": __version__, "rules": rules}},
           "results": results,
           "invocations": [{"executionSuccessful": True, "exitCode": report.exit_status,
                            "toolExecutionNotifications": skipped}]}
    return {"$schema": SCHEMA, "version": "2.1.0", "runs": [run]}


def render(report: Report) -> str:
    return json.dumps(to_dict(report), indent=1, sort_keys=True, ensure_ascii=False) + "\n"
