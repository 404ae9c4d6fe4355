"""``iswhm show SPEC [--dot FILE] [--json]``: the variable table of a model, optionally its Graphviz graph.

``--dot -`` prints only the DOT text on stdout (pipe it to ``dot -Tsvg``); ``--json`` prints the
variables (name, kind, states, parents, CPT rows, module instance) as one ``iswhm-show/1`` document.
"""
from __future__ import annotations

import argparse
import json
import sys

FORMAT = "iswhm-show/1"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("show", help="print a model's variables by kind and its module instances",
                       description="Load SPEC and print its variables grouped by kind (states, "
                                   "parents, CPT size, module instance) and its module instances.")
    p.add_argument("spec", metavar="SPEC", help="model file in any readable format")
    p.add_argument("--dot", metavar="FILE",
                   help="also write the network as Graphviz DOT to FILE ('-': print only the DOT on stdout): "
                        "node kinds as shapes, module instances as clusters")
    p.add_argument("--json", action="store_true", help=f"print the variables as one {FORMAT} JSON document")
    p.set_defaults(func=run)


def to_json(model) -> str:
    variables = [{"name": v.name, "kind": v.kind.name if v.kind is not None else None, "states": list(v.states),
                  "parents": list(v.parents), "cpt_rows": len(v.cpt), "instance": v.instance}
                 for v in model.variables]
    doc = {"format": FORMAT, "model": model.name, "variables": variables, "instances": dict(model.instances)}
    return json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False) + "\n"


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
    if args.dot == "-":
        sys.stdout.write(dot)              # only DOT on stdout, so it can be piped to Graphviz
        return 0
    sys.stdout.write(to_json(model) if args.json else variable_table(model))
    if args.dot and not args.json:
        print(f"\nwrote {args.dot}")
    return 0
