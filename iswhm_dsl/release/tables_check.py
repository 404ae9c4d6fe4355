"""The ``tables`` check (ISW7xx): DIR is exactly what this iswhm builds from this spec (translation validation).

``iswhm verify SPEC --tables DIR`` lists DIR without following links (a symlink, subdirectory or special
file is refused, ISW712), reads its one certificate within limits (ISW703 when it is not one: unreadable,
too deep, wrongly typed options, integrity hash mismatch), validates the build options it records, runs
the same release build ``iswhm tables`` runs with those options, in memory, and compares every file
byte for byte (ISW704, the first differing line). The list of files comes from the rebuild, never from
the certificate: a file the rebuild makes that DIR lacks is ISW701, a file DIR holds that the rebuild
does not make is ISW702. The certificate is compared field by field with the rebuilt one, so every
claim (equivalence method and error probability, bounds, floor, RAM, flash, hashes, checks) is
recomputed and each difference names its field (ISW705 spec hash, ISW709 any other claim, ISW710
verification). A differing tables file is also parsed back to name its row (ISW706–ISW708,
tables_diagnose.py). With ``--trust-key PUB`` the detached signature ``<model>.cert.json.sig`` must
verify over the certificate (ISW713). A relative DIR that does not exist in the working directory is
looked up beside the spec. Threat model: docs/verify.md.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check
from iswhm_dsl.verify.context import VerifyContext

REGEN = "regenerate with `iswhm tables` into an empty directory; never edit generated files"
SHOWN_FIELDS = 20


class TablesCheck(Check):
    name = "tables"
    title = "Generated runtime tables are exactly what this iswhm builds from the spec (rebuild and compare)"
    needs_circuit = False
    rules = (
        Rule("ISW700", "note", "tables verified",
             "DIR holds exactly the files this iswhm builds from this spec with the options the certificate records, "
             "byte for byte; every claim of the certificate was recomputed (with --trust-key: its signature verifies)."),
        Rule("ISW701", "error", "file missing", "A file the rebuild produces (or the certificate) is not in DIR."),
        Rule("ISW702", "error", "extra file", "DIR holds a regular file the rebuild does not produce."),
        Rule("ISW703", "error", "certificate unreadable, malformed or edited",
             "The certificate cannot be read (a device, too large, not UTF-8 or JSON, nested too deep), is not an "
             "iswhm-cert/1 document, records build options of the wrong type or range (the field is named), does "
             "not build, or its certificate_sha256 integrity hash does not match its content."),
        Rule("ISW704", "error", "file differs from the rebuild",
             "A file's bytes differ from the file this iswhm builds from the spec with the recorded options; the "
             "finding names the first differing line."),
        Rule("ISW705", "error", "stale tables", "The spec's normalised hash differs from the one the tables were "
             "generated from: the spec was edited afterwards. Regenerate with `iswhm tables`."),
        Rule("ISW706", "error", "tables unreadable or inconsistent",
             "The shipped tables file does not parse, breaks a table invariant, or disagrees with its header; the "
             "message names the table row."),
        Rule("ISW707", "error", "table row differs from the rebuilt tables",
             "The shipped tables differ from the rebuilt ones in the named table row (e.g. a parameter off by one "
             "LSB)."),
        Rule("ISW708", "error", "encoded circuit differs from the spec",
             "The circuit the shipped tables encode is not equivalent to the spec's network polynomial (or is not "
             "a valid circuit for it)."),
        Rule("ISW709", "error", "certificate claim differs from the recomputed one",
             "A field of the certificate (bounds, floor, equivalence method or error probability, RAM, flash, a "
             "file hash, a check result, ...) differs from what the rebuild computes; the finding names the field."),
        Rule("ISW710", "error", "verification failed",
             "The certificate records a failed verification, or the spec does not verify now with the recorded "
             "options."),
        Rule("ISW711", "error", "renderer output differs",
             "Retired: a differing generated source is ISW704 (the byte comparison covers every file)."),
        Rule("ISW712", "error", "not a regular file",
             "DIR holds a symbolic link, a subdirectory or a special file; a release is regular files only, and "
             "links are never followed."),
        Rule("ISW713", "error", "signature missing or invalid",
             "--trust-key: <model>.cert.json.sig is missing, malformed, made by another key, or does not verify "
             "over the certificate."),
    )

    def enabled(self, options) -> bool:
        return bool(options.extra.get("tables"))

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        g = parser.add_argument_group("generated tables (ISW7xx)")
        g.add_argument("--tables", metavar="DIR", help="verify that DIR is exactly what `iswhm tables` builds "
                       "from the spec (rebuild and compare)")
        g.add_argument("--trust-key", metavar="PUB", help="with --tables: require a signature by this Ed25519 "
                       "public key (PEM) on the certificate (pip install 'iswhm[sign]')")

    @classmethod
    def options_from_args(cls, args: argparse.Namespace) -> dict:
        return {"tables": getattr(args, "tables", None), "trust_key": getattr(args, "trust_key_loaded", None)}

    # ---- run -----------------------------------------------------------------------------------
    def run(self, ctx: VerifyContext) -> list[Finding]:
        from iswhm_dsl.release import tables_rebuild as rb

        directory = self._directory(ctx)
        if directory.is_symlink() or not directory.is_dir():
            return [self.finding("ISW701", f"{directory} is not a directory of generated tables", _at(directory),
                                 "generate it with `iswhm tables SPEC --target T -o DIR`")]
        regular, refused = rb.listing(directory)
        out = [self.finding("ISW712", f"{name} is {what}; a release holds regular files only", _at(directory / name),
                            REGEN) for name, what in refused]
        certs = sorted(n for n in regular if n.endswith(".cert.json"))
        if len(certs) != 1:
            found = ", ".join(certs) if certs else "none"
            return out + [self.finding("ISW701", f"{directory}: expected exactly one regular *.cert.json, found {found}",
                                       _at(directory), REGEN)]
        cert_path = regular[certs[0]]
        cert, problem = rb.read_certificate(cert_path)
        if problem:
            out.append(self.finding("ISW703", f"{cert_path.name}: {problem}", _at(cert_path), REGEN))
        if cert is None:
            return out
        options, bad = rb.recorded_options(cert)
        out += [self.finding("ISW703", f"{cert_path.name}: {field} {what}", _at(cert_path), REGEN) for field, what in bad]
        if options is None:
            return out
        from iswhm_dsl.errors import IswhmError

        try:
            art = rb.rebuild(ctx.model, ctx.spec_path, options)
        except IswhmError as exc:
            return out + [self.finding("ISW703", f"{cert_path.name}: the recorded options do not build this spec: "
                                       f"{exc.diagnostics[0].message}", _at(cert_path), REGEN)]
        facts = {"directory": str(directory), "certificate": certs[0], "files": sorted(art.files),
                 "target": art.tables.target.name}
        ctx.facts[self.name] = facts
        if not art.passed:
            failing = [f"{f.code}" for f in art.report.findings if art.report.failing(f)]
            out.append(self.finding("ISW710", f"this spec does not verify with the recorded options "
                                    f"({', '.join(sorted(set(failing))) or 'bounds above the target error'})",
                                    _at(cert_path), "fix the spec, then regenerate with `iswhm tables`"))
        out += self._compare(ctx, directory, regular, refused, art, cert, cert_path)
        out += self._signature(ctx, directory, regular, art, facts)
        if not any(f.severity == "error" for f in out):
            eq = next((r.facts for r in art.report.results if r.name == "equivalence"), {})
            signed = (", signature by the trusted key verified" if facts.get("signed") else "")
            out.append(self.finding("ISW700", f"{directory.name}: all {len(art.files)} files are byte for byte what "
                                    f"this iswhm builds from the spec ({art.tables.target.name}; equivalence "
                                    f"{eq.get('method')}, error probability {eq.get('error_probability')}; every "
                                    f"certificate claim recomputed{signed})", _at(directory)))
        return out

    def _directory(self, ctx: VerifyContext) -> Path:
        raw = Path(ctx.options.extra["tables"])
        if not raw.is_absolute() and not raw.exists() and ctx.spec_path:
            beside = Path(ctx.spec_path).parent / raw
            if beside.exists():
                raw = beside
        return raw

    # ---- compare every file with the rebuild ---------------------------------------------------
    def _compare(self, ctx, directory: Path, regular: dict, refused: list, art, cert: dict, cert_path: Path) -> list:
        from iswhm_dsl.errors import IswhmError, Span
        from iswhm_dsl.release import signing, tables_diagnose, tables_rebuild as rb

        out: list[Finding] = []
        skipped = {name for name, _ in refused}
        sig_name = f"{art.tables.model}.cert.json{signing.SUFFIX}"
        for name in sorted(set(regular) - set(art.files) - {sig_name}):
            out.append(self.finding("ISW702", f"{name} is not a file this iswhm builds from the spec",
                                    _at(directory / name), "remove it, or regenerate into an empty directory"))
        contents: dict[str, bytes] = {}
        for name, text in sorted(art.files.items()):
            path = directory / name
            if name in skipped:
                continue                                    # already refused (ISW712)
            if name not in regular:
                out.append(self.finding("ISW701", f"{name} is missing (the rebuild produces it)", _at(path), REGEN))
                continue
            want = text.encode("utf-8") if isinstance(text, str) else text
            try:
                have = rb.read_file(path)
            except IswhmError as exc:
                out.append(self.finding("ISW704", f"{name}: {exc.diagnostics[0].message}", _at(path), REGEN))
                continue
            contents[name] = have
            if have != want:
                line = rb.first_line(have, want)
                out.append(self.finding("ISW704", f"{name} differs from the rebuilt file from line {line}",
                                        Location(span=Span(str(path), line, 1), file=str(path)), REGEN))
        tname, hname = f"{art.tables.model}_tables.c", f"{art.tables.model}_tables.h"
        if tname in contents and contents[tname] != art.files[tname].encode("utf-8"):
            header = contents.get(hname)
            out += tables_diagnose.explain(self, ctx, directory / tname, contents[tname].decode("utf-8", "replace"),
                                           directory / hname, None if header is None else
                                           header.decode("utf-8", "replace"), art)
        out += self._claims(cert, art, cert_path)
        return out

    def _claims(self, cert: dict, art, cert_path: Path) -> list[Finding]:
        """Every field of the shipped certificate against the rebuilt one."""
        import json

        from iswhm_dsl.codegen import certificate
        from iswhm_dsl.release import tables_rebuild as rb

        want = json.loads(art.files[f"{art.tables.model}.cert.json"])
        skip = {certificate.HASH_KEY}
        diffs = rb.json_differences({k: v for k, v in cert.items() if k not in skip},
                                    {k: v for k, v in want.items() if k not in skip})
        diffs.sort(key=lambda d: (not d[0].startswith(("spec.", "verified")), d[0]))   # stale / failed first
        out = []
        for field, claimed, recomputed in diffs[:SHOWN_FIELDS]:
            code = "ISW705" if field.startswith("spec.") else "ISW710" if field == "verified" else "ISW709"
            out.append(self.finding(code, f"{cert_path.name}: {field} is {_show(claimed)}, the rebuild gives "
                                    f"{_show(recomputed)}", _at(cert_path), REGEN))
        if len(diffs) > SHOWN_FIELDS:
            out.append(self.finding("ISW709", f"{cert_path.name}: {len(diffs) - SHOWN_FIELDS} more fields differ "
                                    "from the rebuild", _at(cert_path), REGEN))
        return out

    # ---- authenticity ----------------------------------------------------------------------------
    def _signature(self, ctx, directory: Path, regular: dict, art, facts: dict) -> list[Finding]:
        from iswhm_dsl.errors import IswhmError
        from iswhm_dsl.release import signing, tables_rebuild as rb

        key = ctx.options.extra.get("trust_key")
        sig_name = f"{art.tables.model}.cert.json{signing.SUFFIX}"
        cert_name = f"{art.tables.model}.cert.json"
        if key is None:
            facts["signature"] = "present, not checked (no --trust-key)" if sig_name in regular else "none"
            return []
        where = _at(directory / sig_name)
        hint = "sign the release with `iswhm tables --sign-key KEY` (the holder of the trusted key)"
        if sig_name not in regular:
            return [self.finding("ISW713", f"{sig_name} is missing: --trust-key needs a signed release", where, hint)]
        if cert_name not in regular:
            return [self.finding("ISW713", f"{sig_name}: there is no {cert_name} to check it against", where, hint)]
        try:
            text = rb.read_file(directory / sig_name).decode("utf-8", "replace")
            cert_bytes = rb.read_file(directory / cert_name)
        except IswhmError as exc:
            return [self.finding("ISW713", f"{sig_name}: {exc.diagnostics[0].message}", where, hint)]
        problem = signing.check(key, cert_bytes, text)
        if problem:
            return [self.finding("ISW713", f"{sig_name}: {problem}", where, hint)]
        facts["signed"] = signing.key_id(key)
        return []


def _at(path: Path) -> Location:
    from iswhm_dsl.errors import Span

    return Location(span=Span(str(path)), file=str(path))


def _show(value) -> str:
    import json

    try:
        text = json.dumps(value, sort_keys=True)
    except (TypeError, ValueError, RecursionError):
        text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


__all__ = ["TablesCheck"]
