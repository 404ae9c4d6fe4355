"""The ``tables`` check (ISW7xx): generated runtime tables on disk still encode the verified spec.

``iswhm verify SPEC --tables DIR`` re-reads DIR: the certificate's seal (a hand edit is refused), the
file list (missing and extra files), every file's sha256, the spec hash (a stale table after a spec
edit), then parses ``<model>_tables.c`` back, checks it row by row against the tables the shipped
circuit gives on the certified target (a constant changed by one bit names its table row), rebuilds
the circuit the tables encode and re-runs the verifier's equivalence check and the error bounds
against the spec, and re-renders the evaluator and telemetry sources to confirm they are the tool's.
A relative DIR that does not exist in the working directory is looked up beside the spec.
"""
from __future__ import annotations

import argparse
from fractions import Fraction
from pathlib import Path

from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check
from iswhm_dsl.verify.context import VerifyContext, VerifyOptions


class TablesCheck(Check):
    name = "tables"
    title = "Generated runtime tables encode the verified spec (certificate, hashes, rebuild)"
    needs_circuit = False
    rules = (
        Rule("ISW700", "note", "tables verified",
             "The certificate is sealed, every file matches its hash, the tables rebuild into a circuit equivalent "
             "to the spec (method and error probability stated) with the certified bounds."),
        Rule("ISW701", "error", "file missing", "A file the certificate lists (or the certificate itself) is not in DIR."),
        Rule("ISW702", "error", "extra file", "DIR holds a file the certificate does not cover."),
        Rule("ISW703", "error", "certificate edited or unreadable",
             "The certificate's certificate_sha256 does not match its content (hand edit), or it is not a "
             "certificate."),
        Rule("ISW704", "error", "file changed since generation", "A file's sha256 differs from the certificate's."),
        Rule("ISW705", "error", "stale tables", "The spec's normalised hash differs from the one the tables were "
             "generated from: the spec was edited afterwards. Regenerate with `iswhm tables`."),
        Rule("ISW706", "error", "tables unreadable or inconsistent",
             "The tables file does not parse, breaks a table invariant, or disagrees with its header; the message "
             "names the table row."),
        Rule("ISW707", "error", "table row differs from the certified circuit",
             "Rebuilding the tables from the shipped circuit on the certified target gives a different value in "
             "the named table row (e.g. a parameter off by one LSB)."),
        Rule("ISW708", "error", "encoded circuit differs from the spec",
             "The circuit the tables encode is not equivalent to the spec's network polynomial (or is not a valid "
             "circuit for it)."),
        Rule("ISW709", "error", "bounds differ from the certificate",
             "The error bounds recomputed from the tables' circuit, or the runtime floor, differ from what the "
             "certificate states."),
        Rule("ISW710", "error", "certificate records a failed verification",
             "The certificate says verification did not pass when the tables were generated."),
        Rule("ISW711", "error", "generated source differs from the renderer's",
             "The evaluator, tables header or telemetry source is not what this tool renders for these tables."),
    )

    def enabled(self, options) -> bool:
        return bool(options.extra.get("tables"))

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        g = parser.add_argument_group("generated tables (ISW7xx)")
        g.add_argument("--tables", metavar="DIR", help="verify the runtime tables generated into DIR by `iswhm tables`")

    @classmethod
    def options_from_args(cls, args: argparse.Namespace) -> dict:
        return {"tables": getattr(args, "tables", None)}

    # ---- run -----------------------------------------------------------------------------------
    def run(self, ctx: VerifyContext) -> list[Finding]:
        from iswhm_dsl.codegen import certificate

        directory = self._directory(ctx)
        if not directory.is_dir():
            return [self.finding("ISW701", f"{directory} is not a directory of generated tables",
                                 Location(file=str(directory)), "generate it with `iswhm tables SPEC --target T -o DIR`")]
        out: list[Finding] = []
        certs = sorted(p.name for p in directory.glob("*.cert.json"))
        if len(certs) != 1:
            return [self.finding("ISW701", f"{directory}: expected exactly one *.cert.json, found "
                                 f"{len(certs)}{': ' + ', '.join(certs) if certs else ''}", Location(file=str(directory)),
                                 "regenerate with `iswhm tables`")]
        cert_path = directory / certs[0]
        cert, problem = certificate.unseal(cert_path.read_text(encoding="utf-8", errors="replace"))
        if problem:
            out.append(self.finding("ISW703", problem, Location(file=str(cert_path)),
                                    "never edit the certificate; regenerate it with `iswhm tables`"))
            if cert is None or not isinstance(cert.get("files"), dict):
                return out
        facts: dict = {"directory": str(directory), "certificate": certs[0]}
        ctx.facts[self.name] = facts
        out += self._files(directory, cert, cert_path)
        spec_hash = certificate.sha256(certificate.normalised_spec(ctx.model))
        if cert.get("spec", {}).get("sha256") != spec_hash:
            out.append(self.finding("ISW705", f"the tables were generated from a spec hashing to "
                                    f"{cert.get('spec', {}).get('sha256')}, this spec hashes to {spec_hash}",
                                    Location(span=_span(ctx), file=str(cert_path)),
                                    "regenerate with `iswhm tables` (the spec changed since)"))
        if not cert.get("verified", False):
            out.append(self.finding("ISW710", "the certificate records that verification did not pass",
                                    Location(file=str(cert_path))))
        out += self._rebuild(ctx, directory, cert, facts)
        if not any(f.severity == "error" for f in out):
            eq = facts.get("equivalence", {})
            out.append(self.finding("ISW700", f"{directory.name}: {len(cert['files']) + 1} files match the sealed "
                                    f"certificate; the tables ({cert['target']['name']}) rebuild into a circuit "
                                    f"equivalent to the spec ({eq.get('method')}, error probability "
                                    f"{eq.get('error_probability')}) with the certified bounds",
                                    Location(file=str(directory))))
        return out

    def _directory(self, ctx: VerifyContext) -> Path:
        raw = Path(ctx.options.extra["tables"])
        if not raw.is_absolute() and not raw.exists() and ctx.spec_path:
            beside = Path(ctx.spec_path).parent / raw
            if beside.exists():
                raw = beside
        return raw

    # ---- files and hashes ----------------------------------------------------------------------
    def _files(self, directory: Path, cert: dict, cert_path: Path) -> list[Finding]:
        from iswhm_dsl.codegen import certificate

        out = []
        listed = dict(cert["files"])
        present = sorted(p.name for p in directory.iterdir() if p.is_file())
        for name in sorted(set(present) - set(listed) - {cert_path.name}):
            out.append(self.finding("ISW702", f"{name} is not covered by the certificate", Location(file=str(directory / name)),
                                    "remove it, or regenerate into an empty directory"))
        for name, digest in sorted(listed.items()):
            path = directory / name
            if not path.is_file():
                out.append(self.finding("ISW701", f"{name} is listed in the certificate but missing",
                                        Location(file=str(path)), "regenerate with `iswhm tables`"))
                continue
            actual = certificate.sha256(path.read_bytes())
            if actual != digest:
                out.append(self.finding("ISW704", f"{name} hashes to {actual}, the certificate says {digest}",
                                        Location(file=str(path)), "regenerate with `iswhm tables`; never edit "
                                        "generated files"))
        return out

    # ---- parse back, compare, rebuild, equivalence, bounds ---------------------------------------
    def _rebuild(self, ctx: VerifyContext, directory: Path, cert: dict, facts: dict) -> list[Finding]:
        from iswhm_dsl.ac import serialize
        from iswhm_dsl.errors import IswhmError
        from iswhm_dsl.codegen import read_tables_c
        from iswhm_dsl.codegen.names import symbol_prefix
        from iswhm_dsl.tables.layout import build_tables, circuit_of, first_difference

        model = ctx.model
        prefix = cert.get("model", {}).get("c_prefix", "")
        tpath = directory / f"{prefix}_tables.c"
        hpath = directory / f"{prefix}_tables.h"
        cpath = directory / cert.get("circuit", {}).get("file", f"{prefix}.circuit.json")
        if not tpath.is_file() or not cpath.is_file():
            return []                                          # reported as missing files
        text = tpath.read_text(encoding="utf-8", errors="replace")
        try:
            parsed = read_tables_c.parse_tables_c(text, model.names, [v.states for v in model.variables], check_words=False)
        except read_tables_c.ParseError as exc:
            return [self.finding("ISW706", f"{tpath.name}: {exc}", Location(file=str(tpath)))]
        problems = parsed.problems()
        if hpath.is_file():
            problems += [f"{hpath.name}: {p}" for p in read_tables_c.header_problems(parsed, hpath.read_text())]
        if problems:
            return [self.finding("ISW706", f"{tpath.name}: {p}", Location(file=str(tpath), table_row=_row(p)))
                    for p in problems[:10]]
        if parsed.target.name != cert.get("target", {}).get("name"):
            return [self.finding("ISW709", f"the tables are for {parsed.target.name}, the certificate for "
                                 f"{cert.get('target', {}).get('name')}", Location(file=str(tpath)))]
        try:
            shipped = serialize.from_json(cpath.read_text(encoding="utf-8", errors="replace"), str(cpath))
        except IswhmError as exc:
            return [self.finding("ISW708", f"{cpath.name} is not a usable circuit: {exc.diagnostics[0].message}",
                                 Location(file=str(cpath)))]
        from iswhm_dsl.tables.emulate import clamps_of

        out: list[Finding] = []
        try:
            expected = build_tables(shipped, parsed.target, parsed.model, clamps_of(model), model.health_outputs(),
                                    parsed.floor_raw, parsed.derivatives)
        except IswhmError as exc:
            expected = None
            out.append(self.finding("ISW708", f"{cpath.name}: {exc.diagnostics[0].message}", Location(file=str(cpath))))
        if expected is not None:
            diff = first_difference(parsed, expected)
            if diff:
                out.append(self.finding("ISW707", f"{tpath.name}: {diff} (tables / certified circuit on "
                                        f"{parsed.target.name})",
                                        Location(span=_row_span(tpath, text, symbol_prefix(prefix, parsed.target.name), diff), file=str(tpath),
                                                 table_row=_row(diff)),
                                        "regenerate with `iswhm tables`; never edit generated tables"))
            else:                      # the parameters are the circuit's: the lookup words must be theirs
                out += [self.finding("ISW707", f"{tpath.name}: {p}", Location(span=_row_span(tpath, text, symbol_prefix(prefix, parsed.target.name), p),
                                                                             file=str(tpath), table_row=_row(p)),
                                     "regenerate with `iswhm tables`; never edit generated tables")
                        for p in read_tables_c.lookup_word_problems(parsed)[:5]]
            out += self._sources(directory, parsed, cert)
        exact, entries = _params_from(shipped, parsed)
        rebuilt = circuit_of(parsed, exact, entries)
        out += self._equivalence(ctx, rebuilt, tpath, facts)
        out += self._bounds(ctx, rebuilt, parsed, cert, tpath)
        return out

    def _sources(self, directory: Path, parsed, cert: dict) -> list[Finding]:
        from iswhm_dsl.codegen import header, tables_c, telemetry

        meta = {"model": parsed.model, "target": parsed.target.name, "spec_sha256": cert["spec"]["sha256"],
                "circuit_sha256": cert["circuit"]["sha256"]}
        want = tables_c.render_all(parsed, meta)
        bits = int(cert.get("telemetry", {}).get("bits", telemetry.DEFAULT_BITS))
        want.update(telemetry.render_c(telemetry.layout_for(parsed, bits), parsed.model,
                                       header.banner("iswhm_telemetry", meta)))
        out = []
        for name, text in sorted(want.items()):
            path = directory / name
            if name.endswith("_tables.c") or not path.is_file():
                continue
            have = path.read_text(encoding="utf-8", errors="replace")
            if have != text:
                line = next((k + 1 for k, (a, b) in enumerate(zip(have.split("\n"), text.split("\n"))) if a != b),
                            min(have.count("\n"), text.count("\n")) + 1)
                from iswhm_dsl.errors import Span

                out.append(self.finding("ISW711", f"{name} differs from the renderer's output from line {line}",
                                        Location(span=Span(str(path), line, 1), file=str(path)),
                                        "regenerate with `iswhm tables`"))
        return out

    def _equivalence(self, ctx: VerifyContext, rebuilt, tpath: Path, facts: dict) -> list[Finding]:
        from iswhm_dsl.verify.checks.equivalence import EquivalenceCheck

        o = ctx.options
        sub = VerifyContext(ctx.model, VerifyOptions(max_joint=o.max_joint, trials=o.trials, seed=o.seed),
                            spec_path=ctx.spec_path, circuit=rebuilt)
        if sub.circuit() is None:
            return [self.finding("ISW708", f"{tpath.name}: the tables encode an invalid circuit: "
                                 f"{f.message}", Location(file=str(tpath), node=f.location.node))
                    for f in sub.circuit_findings()[:5]]
        found = EquivalenceCheck().run(sub)
        eq = sub.facts.get("equivalence", {})
        facts["equivalence"] = {"method": eq.get("method"), "error_probability": eq.get("error_probability")}
        return [self.finding("ISW708", f"{tpath.name}: the circuit the tables encode differs from the spec: "
                             f"[{f.code}] {f.message}", Location(file=str(tpath), variable=f.location.variable))
                for f in found if f.severity == "error"]

    def _bounds(self, ctx: VerifyContext, rebuilt, parsed, cert: dict, tpath: Path) -> list[Finding]:
        from iswhm_dsl.verify.analysis import bounds

        b = cert.get("bounds", {})
        eps = Fraction(b["target_error"]) if b.get("target_error") else None
        floor = Fraction(b["floor"]) if b.get("floor") else None
        tb = bounds.analyse(rebuilt, parsed.target, ctx.model.health_outputs(), eps, floor, parsed.derivatives)
        got = tb.certificate(ctx.model.names)
        out = []
        differ = [name for name, entry in sorted(got["posteriors"].items())
                  if b.get("posteriors", {}).get(name, {}).get("bound") != entry["bound"]]
        if differ:
            first = differ[0]
            claimed = b.get("posteriors", {}).get(first, {}).get("bound")
            out.append(self.finding("ISW709", f"the bounds recomputed from the tables differ from the certificate on "
                                    f"{len(differ)} health variable(s); first {first}: recomputed "
                                    f"{got['posteriors'][first]['bound']}, certified {claimed}",
                                    Location(file=str(tpath), variable=first)))
        if parsed.target.kind == "fixed" and parsed.floor_raw != tb.floor_raw:
            out.append(self.finding("ISW709", f"{parsed.model}_floor_raw is {parsed.floor_raw}, the certified floor "
                                    f"gives {tb.floor_raw}", Location(file=str(tpath))))
        if int(cert.get("floor_raw", -1)) != parsed.floor_raw:
            out.append(self.finding("ISW709", f"{parsed.model}_floor_raw is {parsed.floor_raw}, the certificate says "
                                    f"{cert.get('floor_raw')}", Location(file=str(tpath))))
        return out


def _params_from(shipped, parsed):
    """Exact parameter values for the rebuilt circuit: the shipped circuit's where the raw word is its
    rounding, else the raw word's own value (so a changed constant changes the rebuilt circuit)."""
    import numpy as np

    from iswhm_dsl.ac.circuit import Op
    from iswhm_dsl.tables.layout import same_word

    nodes = np.flatnonzero(shipped.op == Op.PARAM).tolist()
    t = parsed.target
    exact, entries = [], []
    for k, raw in enumerate(parsed.param):
        if k < len(nodes):
            x = shipped.param_exact[nodes[k]]
            entries.append(shipped.param_entries[nodes[k]])
            exact.append(x if same_word(t.from_fraction(x), raw) else t.to_fraction(raw))
        else:
            entries.append(())
            exact.append(t.to_fraction(raw))
    return exact, entries


def _row(message: str) -> int | None:
    import re

    m = re.search(r"\brow (\d+)", message)
    return int(m.group(1)) if m else None


def _span(ctx):
    from iswhm_dsl.errors import Span

    return Span(ctx.spec_path) if ctx.spec_path else None


def _row_span(path: Path, text: str, prefix: str, diff: str):
    """File, line and column of the differing row inside its C array."""
    import re

    from iswhm_dsl.errors import Span

    m = re.match(r"(\w+) row (\d+)", diff)
    if not m:
        return None
    name, row = f"{prefix}_{m.group(1)}", int(m.group(2))
    decl = re.search(r"const\s+\w+\s+" + re.escape(name) + r"\[\d+\]\s*=\s*\{", text)
    if not decl:
        return None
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
    return None


__all__ = ["TablesCheck"]
