"""The model graph as inline SVG, laid out by a graph-layout library, never by hand.

Graphviz ``dot -Tsvg`` lays out :func:`iswhm_dsl.describe.dot.to_dot` (module instances as clusters)
where it is installed; otherwise grandalf's Sugiyama layered layout (a pure-Python dependency) places
the nodes, one connected component after another, and each module instance is drawn as the rounded
box around its members. Either way every variable is one ``<g class="node">`` whose ``<title>`` is its
name, and every parent link one ``<g class="edge">``, so a reader (or a test) can count them.
"""
from __future__ import annotations

import html
import re
import shutil
import subprocess

from iswhm_dsl.describe.dot import KIND_STYLE, split_instance, to_dot
from iswhm_dsl.model import Kind, Model

SVG_NS = "http://www.w3.org/2000/svg"
NODE_H = 40
CHAR_W = 7.0
GAP = 40           # between connected components, and cluster padding


def kind_colour(kind: Kind | None) -> str:
    m = re.search(r'fillcolor="([^"]+)"', KIND_STYLE.get(kind, ""))
    return m.group(1) if m else "#ffffff"


def _e(text: str) -> str:
    return html.escape(str(text), quote=True)


def have_dot() -> bool:
    return shutil.which("dot") is not None


def render(model: Model, layout: str = "auto") -> tuple[str, str]:
    """(svg text, the layout engine used); ``layout`` is auto | dot | grandalf."""
    if layout == "dot" or (layout == "auto" and have_dot()):
        svg = dot_svg(model)
        if svg is not None:
            return svg, "Graphviz dot"
    return grandalf_svg(model), "grandalf (Sugiyama layered layout)"


def dot_svg(model: Model) -> str | None:
    exe = shutil.which("dot")
    if exe is None:
        return None
    run = subprocess.run([exe, "-Tsvg"], input=to_dot(model), capture_output=True, text=True, timeout=120)
    if run.returncode != 0 or "<svg" not in run.stdout:
        return None
    svg = run.stdout[run.stdout.index("<svg"):]
    svg = re.sub(r"<!--.*?-->\n?", "", svg, flags=re.S)       # version comments: keep the page stable
    svg = svg.replace("<svg ", '<svg class="model-graph" role="img" ', 1)
    svg = re.sub(r' xmlns:xlink="[^"]*"', "", svg)
    return svg


def _size(var) -> tuple[float, float]:
    width = max(len(var.name), len(" | ".join(var.states)), len(f"clamp: {var.clamp}") if var.clamp else 0)
    return CHAR_W * width + 24, NODE_H + (12 if var.clamp else 0)


class _View:
    def __init__(self, w: float, h: float):
        self.w, self.h, self.xy = w, h, (0.0, 0.0)


class _EdgeView:
    def __init__(self):
        self.points: list = []

    def setpath(self, points) -> None:
        self.points = [tuple(p) for p in points]


def layout_positions(model: Model) -> tuple[dict[str, tuple[float, float]], dict[tuple[str, str], list]]:
    """Node centres and edge polylines from grandalf, components placed left to right."""
    from grandalf.graphs import Edge, Vertex, graph_core
    from grandalf.layouts import SugiyamaLayout

    vertices = {v.name: Vertex(v.name) for v in model.variables}
    for var in model.variables:
        vertices[var.name].view = _View(*_size(var))
    edges = []
    for var in model.variables:
        for p in var.parents:
            e = Edge(vertices[p], vertices[var.name])
            e.view = _EdgeView()
            edges.append(((p, var.name), e))
    centres: dict[str, tuple[float, float]] = {}
    x0 = 0.0
    for names in _components(model):
        # graph_core built in declaration order: grandalf's Graph() collects edges in a set, whose
        # order changes from run to run; this keeps the layout byte-stable.
        members = set(names)
        mine = [e for (p, _), e in edges if p in members]
        comp = graph_core([vertices[n] for n in names], mine)
        sug = SugiyamaLayout(comp)
        sug.yspace, sug.xspace = 70, 30
        sug.init_all(roots=[vertices[n] for n in names if not model[n].parents] or None)
        sug.draw(3)
        shift = x0 - min(vertices[n].view.xy[0] - vertices[n].view.w / 2 for n in names)
        for n in names:
            centres[n] = (vertices[n].view.xy[0] + shift, vertices[n].view.xy[1])
        for e in mine:
            e.view.points = [(x + shift, y) for x, y in e.view.points]
        x0 = max(centres[n][0] + vertices[n].view.w / 2 for n in names) + GAP
    paths = {key: (e.view.points or [centres[key[0]], centres[key[1]]]) for key, e in edges}
    return centres, paths


def _components(model: Model) -> list[list[str]]:
    """Connected components (ignoring direction), each in declaration order, ordered by first member."""
    root = {v.name: v.name for v in model.variables}

    def find(n: str) -> str:
        while root[n] != n:
            root[n] = root[root[n]]
            n = root[n]
        return n

    for v in model.variables:
        for p in v.parents:
            a, b = find(p), find(v.name)
            if a != b:
                root[max(a, b, key=model.index)] = min(a, b, key=model.index)
    groups: dict[str, list[str]] = {}
    for v in model.variables:
        groups.setdefault(find(v.name), []).append(v.name)
    return list(groups.values())


def _clusters(model: Model) -> dict[str, list[str]]:
    """Every module-instance path (and its prefixes) -> the variables under it."""
    out: dict[str, list[str]] = {}
    for v in model.variables:
        if not v.instance:
            continue
        parts = split_instance(v.instance)
        for k in range(len(parts)):
            out.setdefault(".".join(parts[: k + 1]), []).append(v.name)
    return out


def grandalf_svg(model: Model) -> str:
    centres, paths = layout_positions(model)
    sizes = {v.name: _size(v) for v in model.variables}
    boxes = {}
    for path, names in _clusters(model).items():
        depth = path.count(".") + 1
        pad = GAP / 2 - 4 * depth if depth < 4 else 6
        x1 = min(centres[n][0] - sizes[n][0] / 2 for n in names) - pad
        y1 = min(centres[n][1] - sizes[n][1] / 2 for n in names) - pad - 12
        x2 = max(centres[n][0] + sizes[n][0] / 2 for n in names) + pad
        y2 = max(centres[n][1] + sizes[n][1] / 2 for n in names) + pad
        boxes[path] = (x1, y1, x2, y2)
    xs = [c[0] - sizes[n][0] / 2 for n, c in centres.items()] + [b[0] for b in boxes.values()]
    ys = [c[1] - sizes[n][1] / 2 for n, c in centres.items()] + [b[1] for b in boxes.values()]
    xe = [c[0] + sizes[n][0] / 2 for n, c in centres.items()] + [b[2] for b in boxes.values()]
    ye = [c[1] + sizes[n][1] / 2 for n, c in centres.items()] + [b[3] for b in boxes.values()]
    ox, oy = min(xs) - 10, min(ys) - 10
    w, h = max(xe) - ox + 10, max(ye) - oy + 10

    def pt(x: float, y: float) -> str:
        return f"{x - ox:.1f},{y - oy:.1f}"

    out = [f'<svg class="model-graph" role="img" xmlns="{SVG_NS}" width="{w:.0f}" height="{h:.0f}" '
           f'viewBox="0 0 {w:.1f} {h:.1f}" font-family="Helvetica, Arial, sans-serif" font-size="11">',
           f"<title>{_e(model.name)}</title>",
           '<defs><marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" '
           'orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#555"/></marker></defs>']
    for path, (x1, y1, x2, y2) in boxes.items():
        out.append(f'<g class="cluster"><title>{_e(path)}</title>'
                   f'<rect x="{x1 - ox:.1f}" y="{y1 - oy:.1f}" width="{x2 - x1:.1f}" height="{y2 - y1:.1f}" rx="8" '
                   f'fill="none" stroke="#888"/><text x="{x1 - ox + 6:.1f}" y="{y1 - oy + 13:.1f}" '
                   f'fill="#555">{_e(split_instance(path)[-1])}</text></g>')
    for (p, c), points in paths.items():
        (x, y), (cx, cy) = points[-1], centres[c]
        points = list(points[:-1]) + [(x, cy - sizes[c][1] / 2)]      # end on the child's top edge
        out.append(f'<g class="edge"><title>{_e(p)}-&gt;{_e(c)}</title><polyline fill="none" stroke="#555" '
                   f'marker-end="url(#arrow)" points="{" ".join(pt(*q) for q in points)}"/></g>')
    for var in model.variables:
        (cx, cy), (nw, nh) = centres[var.name], sizes[var.name]
        lines = [var.name, " | ".join(var.states)] + ([f"clamp: {var.clamp}"] if var.clamp else [])
        kind = var.kind.value if var.kind else "none"
        stroke = ' stroke-width="2.5"' if var.clamp else ""
        out.append(f'<g class="node" data-kind="{kind}"><title>{_e(var.name)}</title>'
                   f'<rect x="{cx - nw / 2 - ox:.1f}" y="{cy - nh / 2 - oy:.1f}" width="{nw:.1f}" height="{nh:.1f}" '
                   f'rx="{4 if var.kind is Kind.CMD else 14}" fill="{kind_colour(var.kind)}" stroke="#333"{stroke}/>')
        for i, line in enumerate(lines):
            y = cy - nh / 2 + 15 + 13 * i
            weight = ' font-weight="bold"' if i == 0 else ""
            out.append(f'<text x="{cx - ox:.1f}" y="{y - oy:.1f}" text-anchor="middle"{weight}>{_e(line)}</text>')
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out)
