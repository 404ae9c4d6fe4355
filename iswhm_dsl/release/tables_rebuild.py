"""What ``verify --tables`` reads from DIR and how it rebuilds it (used by tables_check.py).

``listing`` splits DIR into regular files and entries it refuses (symlinks, subdirectories, devices,
FIFOs, sockets) without following any link; ``read_certificate`` reads the one certificate within limits;
``recorded_options`` validates the build options it records (type and range of each); ``rebuild`` runs
the release build ``iswhm tables`` uses with them, in memory; ``first_line`` and ``json_differences``
locate what differs.
"""
from __future__ import annotations

import os
import stat
from fractions import Fraction
from pathlib import Path

MAX_BOUNDS_SEARCH = 1 << 16
MAX_SEED = (1 << 63) - 1


def listing(directory: Path) -> tuple[dict[str, Path], list[tuple[str, str]]]:
    """(regular files by name, [(name, what it is)] for every other entry), links not followed."""
    regular: dict[str, Path] = {}
    refused: list[tuple[str, str]] = []
    with os.scandir(directory) as it:
        for entry in sorted(it, key=lambda e: e.name):
            st = entry.stat(follow_symlinks=False)
            if stat.S_ISLNK(st.st_mode):
                refused.append((entry.name, "a symbolic link"))
            elif stat.S_ISDIR(st.st_mode):
                refused.append((entry.name, "a subdirectory"))
            elif not stat.S_ISREG(st.st_mode):
                refused.append((entry.name, "a special file (device, FIFO or socket)"))
            else:
                regular[entry.name] = Path(entry.path)
    return regular, refused


def read_file(path: Path) -> bytes:
    """The bytes of a regular file (iswhm_dsl.io limits; IswhmError when unreadable)."""
    from iswhm_dsl.io import read_bytes

    return read_bytes(path)


def read_certificate(path: Path) -> tuple[dict | None, str | None]:
    """(document, problem): problem is None for a certificate whose integrity hash matches."""
    from iswhm_dsl.codegen import certificate
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.io import read_text

    try:
        text = read_text(path, certificate.MAX_BYTES)
    except IswhmError as exc:
        return None, f"cannot be read: {exc.diagnostics[0].message}"
    return certificate.parse(text)


def _fraction(value, field: str, problems: list) -> Fraction | None:
    if value is None:
        return None
    if not isinstance(value, str) or len(value) > 200:
        problems.append((field, f"must be null or an exact fraction string, not {_show(value)}"))
        return None
    try:
        x = Fraction(value)
    except (ValueError, ZeroDivisionError):
        problems.append((field, f"is not a fraction: {_show(value)}"))
        return None
    if not (0 < x < 1):
        problems.append((field, f"must be in (0, 1), not {value}"))
        return None
    return x


def _int(value, field: str, lo: int, hi: int, problems: list) -> int | None:
    if isinstance(value, bool) or not isinstance(value, int):
        problems.append((field, f"must be an integer, not {_show(value)}"))
        return None
    if not (lo <= value <= hi):
        problems.append((field, f"must be in {lo}..{hi}, not {value}"))
        return None
    return value


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _legacy_options(doc: dict) -> dict:
    """The options a certificate written before ``options`` was recorded implies (the defaults it was built with)."""
    from iswhm_dsl.release.build import DEFAULT_SEARCH

    def get(*keys):
        node = doc
        for k in keys:
            node = node.get(k) if isinstance(node, dict) else None
        return node
    return {"target": get("target", "name"), "target_error": get("bounds", "target_error"), "floor": None,
            "telemetry_bits": get("telemetry", "bits"), "bounds_search": DEFAULT_SEARCH, "seed": 0,
            "derivatives": "health"}


def recorded_options(doc: dict) -> tuple[dict | None, list[tuple[str, str]]]:
    """(build options, []) or (None, [(field, problem), ...]) for the options a certificate records."""
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.release.build import resolve_target

    raw = doc.get("options", None)
    field = "options"
    if raw is None:
        raw, field = _legacy_options(doc), "(options implied by an older certificate)"
    if not isinstance(raw, dict):
        return None, [("options", f"must be a mapping, not {_show(raw)}")]
    problems: list = []
    known = {"target", "target_error", "floor", "telemetry_bits", "bounds_search", "seed", "derivatives"}
    for k in sorted(set(raw) - known):
        problems.append((f"options.{_show(k)}", "is not a build option"))
    name = raw.get("target")
    target = None
    if not isinstance(name, str) or not (1 <= len(name) <= 32):
        problems.append(("options.target", f"must be a target name, not {_show(name)}"))
    else:
        try:
            target = resolve_target(name, None)
        except IswhmError as exc:
            problems.append(("options.target", exc.diagnostics[0].message))
    eps = _fraction(raw.get("target_error"), "options.target_error", problems)
    floor = _fraction(raw.get("floor"), "options.floor", problems)
    bits = _int(raw.get("telemetry_bits"), "options.telemetry_bits", 1, 16, problems)
    search = _int(raw.get("bounds_search"), "options.bounds_search", 0, MAX_BOUNDS_SEARCH, problems)
    seed = _int(raw.get("seed"), "options.seed", -MAX_SEED, MAX_SEED, problems)
    deriv = raw.get("derivatives")
    if deriv not in ("health", "all"):
        problems.append(("options.derivatives", f"must be \"health\" or \"all\", not {_show(deriv)}"))
    if problems:
        if field != "options":
            problems = [(f"{f} {field}", p) for f, p in problems]
        return None, problems
    return {"target": target, "eps": eps, "floor": floor, "telemetry_bits": bits, "bounds_search": search,
            "seed": seed, "derivatives": deriv}, []


def rebuild(model, spec_path: str, options: dict):
    """The release ``iswhm tables`` builds from this spec with these options (in memory)."""
    from iswhm_dsl.release.build import build_artifacts

    return build_artifacts(model, spec_path, options["target"], options["eps"], options["floor"],
                           options["telemetry_bits"], options["bounds_search"], options["seed"],
                           options["derivatives"], widest_safe=False)


def first_line(have: bytes, want: bytes) -> int:
    """1-based number of the first line where two texts differ."""
    a, b = have.split(b"\n"), want.split(b"\n")
    for k, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return k + 1
    return min(len(a), len(b)) + (0 if len(a) == len(b) else 1)


def json_differences(have, want, path: str = "", depth: int = 0) -> list[tuple[str, object, object]]:
    """[(dotted field, claimed, recomputed)] for every leaf where two JSON values differ (sorted); below
    depth 16 (deeper than any certificate) a differing subtree is one difference."""
    if depth > 16:
        return [] if _same(have, want) else [(path, "(a nested value)", want)]
    if isinstance(have, dict) and isinstance(want, dict):
        out = []
        for k in sorted(set(have) | set(want), key=str):
            sub = f"{path}.{k}" if path else str(k)
            if k not in have:
                out.append((sub, "(absent)", want[k]))
            elif k not in want:
                out.append((sub, have[k], "(absent)"))
            else:
                out += json_differences(have[k], want[k], sub, depth + 1)
        return out
    if isinstance(have, list) and isinstance(want, list) and len(have) == len(want):
        out = []
        for k, (x, y) in enumerate(zip(have, want)):
            out += json_differences(x, y, f"{path}[{k}]", depth + 1)
        return out
    if type(have) is not type(want) or have != want:
        return [(path, have, want)]
    return []


def _same(a, b) -> bool:
    from iswhm_dsl.codegen.certificate import canonical

    try:
        return canonical(a) == canonical(b)
    except (ValueError, RecursionError):
        return False


__all__ = ["first_line", "json_differences", "listing", "read_certificate", "read_file", "rebuild",
           "recorded_options"]
