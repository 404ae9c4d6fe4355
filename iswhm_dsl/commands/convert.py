"""``iswhm convert IN -o OUT``: read a model in one format and write it in another (by extension)."""
from __future__ import annotations

import argparse
import sys

EPILOG = """\
formats by extension: .yaml/.yml and .iswhm (specs), .bif, .net (Hugin), .xmlbif/.xml, .uai;
a trailing .gz compresses the output. Formats that can only be read are refused with E003.
The output is written atomically: on any error an existing OUT is left untouched.
exit status: 0 written, 2 unreadable/invalid input, unwritable format or output error."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="convert a model between file formats",
                       description="Load IN (validated) and write the same model to OUT in the format "
                                   "OUT's extension names.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", metavar="IN", help="model file in any readable format")
    p.add_argument("-o", "--output", metavar="OUT", required=True, help="file to write")
    p.add_argument("--json", action="store_true", help="print what was written and what OUT's format drops as JSON")
    p.set_defaults(func=run)


def encode(path: str, text: str) -> bytes:
    """UTF-8 bytes, gzip-compressed (without a time stamp, so output is reproducible) for ``.gz``."""
    data = text.encode("utf-8")
    if path.lower().endswith(".gz"):
        import gzip

        data = gzip.compress(data, mtime=0)
    return data


def run(args: argparse.Namespace) -> int:
    from iswhm_dsl.errors import Span
    from iswhm_dsl.io import atomic_write
    from iswhm_dsl.loader import format_of, load, read_back, writer

    # refuse an unwritable format before reading anything
    fmt = format_of(args.output)
    write = writer(fmt, Span(args.output))
    model = load(args.input)
    for diag in model.warnings:
        print(diag.format(), file=sys.stderr)
    losses = getattr(sys.modules.get(write.__module__), "losses", None)  # what OUT's format drops
    dropped = list(losses(model)) if losses else []
    for diag in dropped:
        print(diag.format(), file=sys.stderr)
    atomic_write(args.output, encode(args.output, read_back(write(model), fmt, args.output)))
    if args.json:
        import json

        doc = {"format": "iswhm-convert/1", "input": args.input, "output": args.output, "variables": len(model),
               "warnings": [d.format() for d in model.warnings], "losses": [d.format() for d in dropped]}
        sys.stdout.write(json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False) + "\n")
        return 0
    print(f"wrote {args.output}: {len(model)} variables")
    return 0
