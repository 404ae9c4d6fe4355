"""``iswhm show SPEC [--dot FILE]``: the variable table of a model, optionally its Graphviz graph."""
from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("show", help="print a model's variables by kind and its module instances",
                       description="Load SPEC and print its variables grouped by kind (states, "
                                   "parents, CPT size, module instance) and its module instances.")
    p.add_argument("spec", metavar="SPEC", help="model file in any readable format")
    p.add_argument("--dot", metavar="FILE",
                   help="also write the network as Graphviz DOT to FILE ('-' for stdout): node kinds "
                        "as shapes, module instances as clusters")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from iswhm_dsl.io import atomic_write
    from iswhm_dsl.loader import load
    from iswhm_dsl.describe.dot import to_dot
    from iswhm_dsl.describe.model_table import variable_table

    model = load(args.spec)
    dot = to_dot(model) if args.dot else None
    if args.dot and args.dot != "-":
        atomic_write(args.dot, dot)
    for diag in model.warnings:
        print(diag.format(), file=sys.stderr)
    sys.stdout.write(variable_table(model))
    if args.dot == "-":
        sys.stdout.write("\n" + dot)
    elif args.dot:
        print(f"\nwrote {args.dot}")
    return 0
