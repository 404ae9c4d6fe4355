"""Shared by commands: ``--json`` documents of commands owned elsewhere, and the progress context."""
from __future__ import annotations

import argparse
import contextlib
import json
import sys


@contextlib.contextmanager
def progress_for(name: str, args: argparse.Namespace, step: str):
    """One progress line on stderr while ``step`` runs (silent off a terminal, with --quiet or --json)."""
    from iswhm_dsl.commands.progress import Progress

    progress = Progress(name, quiet=getattr(args, "quiet", False) or getattr(args, "json", False))
    progress(step)
    try:
        yield progress
    finally:
        progress.done()


def tables_json(args: argparse.Namespace, art, key=None) -> int:
    """``iswhm tables --json``: write the files (and the certificate's signature with --sign-key) when
    verification and bounds pass, print the outcome."""
    from iswhm_dsl.io import atomic_write_dir

    t, s = art.tables, art.tables.sizes()
    ok = bool(art.report.passed) and art.bounds_ok
    files = dict(art.files)
    if ok and key is not None:
        from iswhm_dsl.release.signing import SUFFIX, sign

        cert = f"{t.model}.cert.json"
        files[cert + SUFFIX] = sign(key, files[cert].encode("utf-8"))
    if ok:
        atomic_write_dir(args.output, files)
    worst = max((float(x.bound) for x in art.bounds.slots), default=0.0)
    doc = {"format": "iswhm-tables/1", "spec": args.spec, "model": t.model, "target": t.target.name,
           "verification_passed": bool(art.report.passed), "bounds_ok": art.bounds_ok,
           "worst_bound": worst, "target_error": None if art.eps is None else float(art.eps),
           "ram_bytes": s["ram_total"], "flash_bytes": s["flash_total"],
           "failing_findings": [f.to_dict() for f in art.report.findings if art.report.failing(f)],
           "written": sorted(files) if ok else [], "output": args.output if ok else None,
           "exit_status": 0 if ok else 1}
    sys.stdout.write(json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False) + "\n")
    return doc["exit_status"]
