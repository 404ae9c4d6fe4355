"""Graphviz DOT text for a Model: node kinds as shapes, module instances as nested clusters.

Output is deterministic (declaration order throughout) and every identifier is a quoted DOT
string, so names such as ``acc[0].health`` or ones holding quotes or backslashes are safe.
"""
from __future__ import annotations

from iswhm_dsl.model import Kind, Model, Variable

# Shapes chosen to read like Figure 6: commands as boxes, sensors doubled, health octagons.
KIND_STYLE: dict[Kind | None, str] = {
    Kind.CMD: 'shape=box, style=filled, fillcolor="#dbe9f6"',
    Kind.SENSOR: 'shape=ellipse, peripheries=2, style=filled, fillcolor="#e2f0d9"',
    Kind.HEALTH: 'shape=octagon, style=filled, fillcolor="#f8d7d7"',
    Kind.STATUS: 'shape=ellipse, style=filled, fillcolor="#fff2cc"',
    Kind.BEHAVIOR: 'shape=diamond, style=filled, fillcolor="#e4dff0"',
    None: "shape=ellipse, style=dashed",
}


def escape(text: str) -> str:
    """Body of a DOT quoted string: backslash and quote escaped, line breaks as ``\\n``."""
    return text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")


def quote(text: str) -> str:
    return '"' + escape(text) + '"'


def label_of(var: Variable) -> str:
    lines = [var.name, " | ".join(var.states)]
    if var.clamp is not None:
        lines.append(f"clamp: {var.clamp}")
    return '"' + "\\n".join(escape(line) for line in lines) + '"'


def split_instance(path: str) -> list[str]:
    """``rover.acc[1]`` -> ``["rover", "acc[1]"]`` (dots inside brackets do not split)."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(path):
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth = max(depth - 1, 0)
        elif ch == "." and depth == 0:
            parts.append(path[start:i])
            start = i + 1
    parts.append(path[start:])
    return parts


def instance_tree(model: Model) -> tuple[dict[str, list[str]], dict[str, list[Variable]]]:
    """Children of every cluster path ("" is the graph itself) and the variables placed in each."""
    children: dict[str, list[str]] = {"": []}
    members: dict[str, list[Variable]] = {"": []}
    for var in model.variables:
        path = ""
        if var.instance:
            parts = split_instance(var.instance)
            for k in range(len(parts)):
                prefix = ".".join(parts[: k + 1])
                if prefix not in children:
                    children[prefix] = []
                    members[prefix] = []
                    children[path].append(prefix)
                path = prefix
        members[path].append(var)
    return children, members


def node_line(var: Variable, indent: str) -> str:
    extra = ", penwidth=2" if var.clamp is not None else ""
    return f"{indent}{quote(var.name)} [{KIND_STYLE.get(var.kind, KIND_STYLE[None])}{extra}, label={label_of(var)}];"


def to_dot(model: Model) -> str:
    """The DOT graph of ``model`` (text ending in a newline)."""
    children, members = instance_tree(model)
    lines = [f"digraph {quote(model.name)} {{",
             '  graph [rankdir=TB, fontname="Helvetica", fontsize=11];',
             '  node [fontname="Helvetica", fontsize=10];',
             '  edge [color="#555555"];']
    # Pre-order walk over the cluster tree with an explicit stack; None marks "close a cluster".
    stack: list[str | None] = list(reversed(children[""]))
    depth = 1
    while stack:
        path = stack.pop()
        if path is None:
            depth -= 1
            lines.append("  " * depth + "}")
            continue
        indent = "  " * depth
        lines.append(f"{indent}subgraph {quote('cluster_' + path)} {{")
        lines.append(f"{indent}  label={quote(split_instance(path)[-1])};")
        lines.append(f'{indent}  style=rounded; color="#888888";')
        lines.extend(node_line(v, indent + "  ") for v in members[path])
        depth += 1
        stack.append(None)
        stack.extend(reversed(children[path]))
    lines.extend(node_line(v, "  ") for v in members[""])
    for var in model.variables:
        for parent in var.parents:
            lines.append(f"  {quote(parent)} -> {quote(var.name)};")
    lines.append("}")
    return "\n".join(lines) + "\n"
