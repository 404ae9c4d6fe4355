"""Why a shipped ``<model>_tables.c`` differs from the rebuilt one (ISW706–ISW708), for tables_check.py.

The byte comparison already refuses the file (ISW704); this says what the difference means: the file
does not parse or breaks a table invariant (ISW706, the row), a table row differs from the rebuilt
tables (ISW707, file:line:col of the row), and the circuit the shipped tables encode is not the spec's
polynomial (ISW708, the verifier's equivalence check on the circuit rebuilt from the shipped tables,
with each parameter's exact value taken from the rebuilt circuit where the word is its rounding).
"""
from __future__ import annotations

from pathlib import Path

from iswhm_dsl.verify.context import VerifyContext, VerifyOptions
from iswhm_dsl.verify.findings import Finding, Location

HINT = "regenerate with `iswhm tables`; never edit generated tables"


def explain(check, ctx: VerifyContext, tpath: Path, text: str, hpath: Path, header: str | None, art) -> list[Finding]:
    from iswhm_dsl.ac import serialize
    from iswhm_dsl.codegen import read_tables_c
    from iswhm_dsl.codegen.names import symbol_prefix
    from iswhm_dsl.tables.layout import circuit_of, first_difference

    model = ctx.model
    prefix = art.tables.model
    try:
        parsed = read_tables_c.parse_tables_c(text, model.names, [v.states for v in model.variables], check_words=False)
    except read_tables_c.ParseError as exc:
        return [check.finding("ISW706", f"{tpath.name}: {exc}", _at(tpath))]
    except (ValueError, IndexError, KeyError, TypeError, OverflowError, RecursionError) as exc:
        return [check.finding("ISW706", f"{tpath.name}: does not parse ({type(exc).__name__})", _at(tpath))]
    problems = parsed.problems()
    if header is not None:
        problems += [f"{hpath.name}: {p}" for p in read_tables_c.header_problems(parsed, header)]
    if problems:
        return [check.finding("ISW706", f"{tpath.name}: {p}", _at(tpath, table_row=_row(p))) for p in problems[:10]]
    if parsed.target.name != art.tables.target.name:
        return [check.finding("ISW707", f"{tpath.name}: the tables are for {parsed.target.name}, the rebuild for "
                              f"{art.tables.target.name}", _at(tpath), HINT)]
    out: list[Finding] = []
    arrays = symbol_prefix(prefix, parsed.target.name)        # the tables' array names carry the target too
    diff = first_difference(parsed, art.tables)
    if diff:
        out.append(check.finding("ISW707", f"{tpath.name}: {diff} (shipped tables / rebuilt tables on "
                                 f"{parsed.target.name})", Location(span=_row_span(tpath, text, arrays, diff),
                                                                    file=str(tpath), table_row=_row(diff)), HINT))
    else:
        out += [check.finding("ISW707", f"{tpath.name}: {p}", Location(span=_row_span(tpath, text, arrays, p),
                                                                     file=str(tpath), table_row=_row(p)), HINT)
                for p in read_tables_c.lookup_word_problems(parsed)[:5]]
    rebuilt_circuit = serialize.from_json(art.files[f"{prefix}.circuit.json"], "<rebuilt>")
    exact, entries = _params_from(rebuilt_circuit, parsed)
    try:
        encoded = circuit_of(parsed, exact, entries)
    except Exception as exc:          # noqa: BLE001 - any failure to rebuild is a finding about the file
        return out + [check.finding("ISW708", f"{tpath.name}: the tables do not encode a circuit ({exc})", _at(tpath))]
    return out + _equivalence(check, ctx, encoded, tpath)


def _equivalence(check, ctx: VerifyContext, encoded, tpath: Path) -> list[Finding]:
    from iswhm_dsl.verify.checks.equivalence import EquivalenceCheck

    o = ctx.options
    sub = VerifyContext(ctx.model, VerifyOptions(max_joint=o.max_joint, trials=o.trials, seed=o.seed),
                        spec_path=ctx.spec_path, circuit=encoded)
    if sub.circuit() is None:
        return [check.finding("ISW708", f"{tpath.name}: the tables encode an invalid circuit: {f.message}",
                              Location(span=_span(tpath), file=str(tpath), node=f.location.node))
                for f in sub.circuit_findings()[:5]]
    return [check.finding("ISW708", f"{tpath.name}: the circuit the tables encode differs from the spec: "
                          f"[{f.code}] {f.message}", Location(span=_span(tpath), file=str(tpath),
                                                              variable=f.location.variable))
            for f in EquivalenceCheck().run(sub) if f.severity == "error"]


def _params_from(circuit, parsed):
    """Exact parameter values for the encoded circuit: the rebuilt circuit's where the raw word is its
    rounding, else the raw word's own value (so a changed constant changes the encoded circuit)."""
    import numpy as np

    from iswhm_dsl.ac.circuit import Op
    from iswhm_dsl.tables.layout import same_word

    nodes = np.flatnonzero(circuit.op == Op.PARAM).tolist()
    t = parsed.target
    exact, entries = [], []
    for k, raw in enumerate(parsed.param):
        if k < len(nodes):
            x = circuit.param_exact[nodes[k]]
            entries.append(circuit.param_entries[nodes[k]])
            exact.append(x if same_word(t.from_fraction(x), raw) else t.to_fraction(raw))
        else:
            entries.append(())
            exact.append(t.to_fraction(raw))
    return exact, entries


def _span(path: Path):
    from iswhm_dsl.errors import Span

    return Span(str(path))


def _at(path: Path, table_row: int | None = None) -> Location:
    return Location(span=_span(path), file=str(path), table_row=table_row)


def _row(message: str) -> int | None:
    import re

    m = re.search(r"\brow (\d+)", message)
    return int(m.group(1)) if m else None


def _row_span(path: Path, text: str, prefix: str, diff: str):
    """File, line and column of the differing row inside its C array."""
    import re

    from iswhm_dsl.errors import Span

    m = re.match(r"(\w+) row (\d+)", diff)
    if not m:
        return Span(str(path))
    name, row = f"{prefix}_{m.group(1)}", int(m.group(2))
    decl = re.search(r"const\s+\w+\s+" + re.escape(name) + r"\[\d+\]\s*=\s*\{", text)
    if not decl:
        return Span(str(path))
    pos = decl.end()
    body_end = text.find("};", pos)
    body = text[pos:body_end]
    depth = count = 0
    for k, ch in enumerate(body):
        if count == row and ch not in " \n,{":
            before = text[:pos + k]
            line = before.count("\n") + 1
            return Span(str(path), line, pos + k - before.rfind("\n"))
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        elif ch == "," and depth == 0:
            count += 1
    return Span(str(path))


__all__ = ["explain"]
