"""``iswhm check SPEC...``: load and validate model files, one summary line per file (``--json``: one document)."""
from __future__ import annotations

import argparse
import json
import sys

EPILOG = """\
exit status:
  0  every file loaded and its model is valid (warnings may be printed)
  2  a file is bad input: it could not be read or parsed (E0xx files, E1xx spec syntax and modules,
     E3xx foreign formats), or its model violates an invariant (E2xx: duplicate names, missing
     parents, cycles, CPT shape, entries outside [0, 1], rows not summing to 1, ...), or bad
     command-line usage. Exit status 1 is kept for failed verifications (iswhm verify).
diagnostics go to stderr as path:line:col: error[CODE]: message; the summary lines go to stdout."""

FORMAT = "iswhm-check/1"
#: top-level keys that mark a file as something other than a spec, and what to do with it instead
NOT_A_SPEC = {"scenario": ("a rover scenario", "run it with `iswhm simulate FILE`"),
              "case": ("a diagnosis test case", "run it with `iswhm test FILE`")}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check", help="load and validate model files",
                       description="Load every SPEC (any readable format) and check the model's "
                                   "invariants.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("specs", nargs="+", metavar="SPEC", help="model file (.yaml, .iswhm, .bif, .net, ...)")
    p.add_argument("--json", action="store_true", help=f"print one {FORMAT} JSON document instead of summary lines")
    p.set_defaults(func=run)


def is_invariant_error(exc) -> bool:
    """A front end that validates while loading still reports E2xx: the file loaded, the model is bad."""
    codes = [d.code for d in exc.diagnostics if d.severity == "error"]
    return bool(codes) and all(code.startswith("E2") for code in codes)


def not_a_spec(exc):
    """An E103 'unknown key scenario/case' at the top level: the file is a scenario or a case, not a spec."""
    from iswhm_dsl.errors import IswhmError

    first = exc.diagnostics[0] if exc.diagnostics else None
    if first is None or first.code != "E103":
        return None
    for key, (what, instead) in NOT_A_SPEC.items():
        if first.message.startswith(f"unknown key '{key}' in the spec"):
            return IswhmError.at("E011", f"this is {what}, not a health-model spec", first.span,
                                 f"{instead}; `iswhm check` reads specs")
    return None


def _diag_dict(d) -> dict:
    out = {"code": d.code, "severity": d.severity, "message": d.message}
    if d.span is not None:
        out["path"] = d.span.path
        if d.span.line > 0:
            out["line"], out["column"] = d.span.line, max(d.span.col, 1)
    if d.hint:
        out["hint"] = d.hint
    return out


def check_one(path: str) -> tuple[int, dict]:
    """Check one file, print its diagnostics (stderr); return its exit status and its JSON entry."""
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.loader import load

    try:
        model = load(path, check=False)
    except IswhmError as exc:
        exc = not_a_spec(exc) or exc
        print(exc.format(), file=sys.stderr)
        status = "invalid" if is_invariant_error(exc) else "error"
        return 2, {"path": path, "status": status, "diagnostics": [_diag_dict(d) for d in exc.diagnostics]}
    problems = model.problems()
    diags = list(model.warnings) + problems
    for diag in diags:
        print(diag.format(), file=sys.stderr)
    errors = [d for d in problems if d.severity == "error"]
    entry = {"path": path, "status": "invalid" if errors else "ok", "variables": len(model),
             "diagnostics": [_diag_dict(d) for d in diags]}
    return (2 if errors else 0), entry


def run(args: argparse.Namespace) -> int:
    status, files = 0, []
    for path in args.specs:
        one, entry = check_one(path)
        status = max(status, one)
        files.append(entry)
        if not args.json:
            if entry["status"] == "ok":
                print(f"ok {path}: {entry['variables']} variables")
            elif entry["status"] == "invalid":
                print(f"invalid {path}: {sum(d['severity'] == 'error' for d in entry['diagnostics'])} error(s)")
            else:
                print(f"error {path}: cannot be loaded")
    if args.json:
        doc = {"format": FORMAT, "exit_status": status, "files": files}
        sys.stdout.write(json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False) + "\n")
    return status
