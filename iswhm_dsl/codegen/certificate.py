"""The certificate ``<model>.cert.json``: what ties generated tables to their spec, and what was proved about them.

It records the sha256 of the normalised spec (the YAML writer's text of the flat Model, so formatting
and comments do not matter but every CPT value does), of the circuit JSON and of every generated
file; the tool version; each verification check with its result; the equivalence method and its
error probability; the certified error bound of every health posterior with its P(e) floor; RAM and
flash; and the options it was built with (``options``: target, target error, floor, telemetry bits, bounds
search, seed, derivatives), which ``iswhm verify --tables`` rebuilds with. ``certificate_sha256`` is the
sha256 of the canonical JSON (sorted keys, no whitespace) of everything else: an *integrity hash* that
catches accidental edits and corruption (:func:`parse`). It is not a seal: anyone can recompute it, so
``verify --tables`` recomputes every claim from the spec, and authenticity comes from a detached
signature (release/signing.py). No timestamps: same input, same bytes.
"""
from __future__ import annotations

import hashlib
import json

from iswhm_dsl import __version__

FORMAT = "iswhm-cert/1"
HASH_KEY = "certificate_sha256"
MAX_BYTES = 4 * 1024 * 1024     # a certificate is a few KiB; refuse anything near this


def sha256(data: str | bytes) -> str:
    return hashlib.sha256(data.encode("utf-8") if isinstance(data, str) else data).hexdigest()


def normalised_spec(model) -> str:
    """The spec text every hash is taken over: the YAML writer's output of the flat Model."""
    from iswhm_dsl.loader import dumps

    return dumps(model, ".yaml")


def canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def with_hash(body: dict) -> str:
    """The certificate file text: ``body`` plus its integrity hash, pretty-printed with sorted keys."""
    doc = dict(body)
    doc.pop(HASH_KEY, None)
    doc[HASH_KEY] = sha256(canonical(doc))
    return json.dumps(doc, sort_keys=True, indent=1, ensure_ascii=True, allow_nan=False) + "\n"


def parse(text: str) -> tuple[dict | None, str | None]:
    """(certificate, None) when it is an iswhm-cert/1 document whose integrity hash matches, else
    (document or None, what is wrong). Never raises on bad text (deep nesting, NaN, huge numbers)."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
    except (ValueError, RecursionError) as exc:
        return None, f"not a usable JSON document ({type(exc).__name__}: nested too deep or a number too long)"
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        return None, f"not an {FORMAT} document"
    claimed = doc.get(HASH_KEY)
    rest = {k: v for k, v in doc.items() if k != HASH_KEY}
    try:
        actual = sha256(canonical(rest))
    except (ValueError, RecursionError):
        return None, "not a usable JSON document (NaN, infinity or nesting too deep)"
    if claimed != actual:
        return doc, (f"{HASH_KEY} is {claimed}, the content hashes to {actual}: the certificate was edited or "
                     "corrupted")
    return doc, None


def check_summary(report) -> list[dict]:
    """Each verification check with its status and finding counts (from a pipeline Report)."""
    out = []
    for r in report.results:
        out.append({"check": r.name, "status": r.status, "errors": r.count("error"), "warnings": r.count("warning"),
                    "notes": r.count("note"), **({"reason": r.reason} if r.reason else {}),
                    "codes": sorted({f.code for f in r.findings})})
    return out


def equivalence_summary(report) -> dict:
    for r in report.results:
        if r.name == "equivalence":
            f = r.facts
            return {"method": f.get("method"), "error_probability": f.get("error_probability"),
                    "equivalent": bool(f.get("equivalent")), "modes": f.get("modes", []),
                    **({"trials": f["trials"], "prime": f["prime"], "seed": f["seed"]} if "trials" in f else {})}
    return {"method": None, "error_probability": None, "equivalent": False}


def build(model, tables, circuit_json: str, files: dict[str, str], report, bounds, telemetry: dict,
          eps, sizes: dict, options: dict | None = None) -> str:
    """The certificate text (with its integrity hash); ``options`` are the build options to record."""
    t = tables.target
    body = {
        "format": FORMAT,
        "tool": {"name": "iswhm", "version": __version__},
        "model": {"name": model.name, "c_prefix": tables.model, "variables": len(model.variables)},
        "spec": {"sha256": sha256(normalised_spec(model)),
                 "normalisation": "iswhm_dsl.loader.dumps(model, '.yaml') of the loaded flat Model"},
        "circuit": {"file": f"{tables.model}.circuit.json", "sha256": sha256(circuit_json),
                    "nodes": tables.n_nodes, "edges": len(tables.child)},
        "target": {"name": t.name, "kind": t.kind, "word_bits": t.word_bits,
                   "frac_bits": getattr(t, "frac_bits", None)},
        "files": {name: sha256(text) for name, text in sorted(files.items())},
        "checks": check_summary(report),
        "verified": bool(report.passed),
        "equivalence": equivalence_summary(report),
        "bounds": {**bounds.certificate(model.names), "target_error": None if eps is None else str(eps),
                   "target_error_float": None if eps is None else float(eps)},
        "floor_raw": int(tables.floor_raw),
        "sizes": sizes,
        "telemetry": telemetry,
    }
    if options is not None:
        body["options"] = options
    return with_hash(body)


__all__ = ["FORMAT", "HASH_KEY", "MAX_BYTES", "build", "canonical", "normalised_spec", "parse", "sha256", "with_hash"]
