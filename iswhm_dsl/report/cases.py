"""Diagnosis cases in the report: run through ``iswhm_dsl.diagnosis`` (the same runner as ``iswhm
test``), scored, and each drawn as an inline SVG trace of every health node's P(ok) over time with the
threshold, the onset, the deadline and each culprit's detection marked."""
from __future__ import annotations

from iswhm_dsl.report.sections import a, t, table

W, H, ML, MR, MT, MB = 860, 240, 50, 170, 16, 34
PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#7f7f7f",
           "#bcbd22")


def run_cases(paths) -> list:
    """Load every case first (a bad one raises IswhmError: nothing is run), then run each:
    [(result, records)]."""
    from iswhm_dsl.diagnosis.case_file import load_case
    from iswhm_dsl.diagnosis.case_run import records_of, score

    cases = [load_case(p) for p in paths]
    out = []
    for case in cases:
        records, period, engine = records_of(case)
        out.append((score(case, records, period, engine), records))
    return out


def plot(result, records) -> str:
    ex = result.case.expect
    if not records:
        return "<p>No ISWHM cycles.</p>"
    t0, t1 = 0.0, max(max(r.t_ms for r in records), 1.0)
    pw, ph = W - ML - MR, H - MT - MB

    def x(v: float) -> float:
        return ML + (v - t0) / (t1 - t0) * pw

    def y(p: float) -> float:
        return MT + (1.0 - min(max(p, 0.0), 1.0)) * ph

    nodes = list(records[0].posteriors)
    out = [f'<svg class="trace" xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" '
           'font-family="Helvetica, Arial, sans-serif" font-size="10">',
           f"<title>{t(result.case.name)}: P(ok) of every health node</title>",
           f'<rect x="{ML}" y="{MT}" width="{pw}" height="{ph}" fill="#fff" stroke="#999"/>']
    for p in (0.0, 0.5, 1.0):
        out.append(f'<text x="{ML - 6}" y="{y(p) + 3:.1f}" text-anchor="end">{p:g}</text>')
    for k in range(6):
        v = t0 + (t1 - t0) * k / 5
        out.append(f'<text x="{x(v):.1f}" y="{H - MB + 14}" text-anchor="middle">{v / 1000:g} s</text>')
    out.append(f'<text x="{ML + pw / 2}" y="{H - 4}" text-anchor="middle">time</text>')
    out.append(f'<line x1="{ML}" x2="{ML + pw}" y1="{y(ex.threshold):.1f}" y2="{y(ex.threshold):.1f}" '
               f'stroke="#444" stroke-dasharray="4 3"><title>threshold {ex.threshold:g}</title></line>')
    if ex.onset_ms is not None:
        out.append(f'<line x1="{x(ex.onset_ms):.1f}" x2="{x(ex.onset_ms):.1f}" y1="{MT}" y2="{MT + ph}" stroke="#d62728">'
                   f'<title>onset {ex.onset_ms:g} ms</title></line>'
                   f'<text x="{x(ex.onset_ms) + 3:.1f}" y="{MT + 10}" fill="#d62728">onset</text>')
    if result.deadline_ms is not None and result.deadline_ms <= t1:
        out.append(f'<line x1="{x(result.deadline_ms):.1f}" x2="{x(result.deadline_ms):.1f}" y1="{MT}" y2="{MT + ph}" '
                   f'stroke="#ff7f0e" stroke-dasharray="2 2"><title>deadline {result.deadline_ms:g} ms</title></line>')
    for i, node in enumerate(nodes):
        colour = PALETTE[i % len(PALETTE)]
        pts = " ".join(f"{x(r.t_ms):.1f},{y(r.posteriors[node]):.1f}" for r in records)
        width = 2.2 if node in ex.culprits else 1.2
        out.append(f'<polyline class="series" fill="none" stroke="{colour}" stroke-width="{width}" points="{pts}">'
                   f"<title>{t(node)}</title></polyline>")
        ly = MT + 12 + 13 * i
        if ly < H - MB:
            out.append(f'<line x1="{W - MR + 10}" x2="{W - MR + 26}" y1="{ly - 3}" y2="{ly - 3}" stroke="{colour}" '
                       f'stroke-width="{width}"/><text x="{W - MR + 30}" y="{ly}">{t(node)}</text>')
    for node, when in result.detected.items():
        if when is not None:
            p = next(r.posteriors[node] for r in records if r.t_ms == when)
            out.append(f'<circle cx="{x(when):.1f}" cy="{y(p):.1f}" r="4" fill="none" stroke="#000">'
                       f"<title>{t(node)} detected at {when:g} ms</title></circle>")
    out.append("</svg>")
    return "\n".join(out)


def section(runs) -> str:
    if not runs:
        return "<p>No diagnosis cases given (<code>--cases CASE...</code>).</p>"
    rows = []
    for r, _ in runs:
        lat = "; ".join(f"{n}: {v:g} ms" if v is not None else f"{n}: not detected" for n, v in r.latencies.items())
        fa = r.first_false_alarm
        rows.append([f'<a href="#case-{a(r.case.name)}">{t(r.case.name)}</a>',
                     f'<span class="status {"passed" if r.passed else "failed"}">{"PASS" if r.passed else "FAIL"}</span>',
                     t(r.case.target), str(r.cycles), t(lat or "no fault expected"),
                     t(f"{fa[0]} at {fa[1]:g} ms (P(ok) {fa[2]:.3f})" if fa else "none")])
    out = [table(["case", "result", "target", "cycles", "detection latency", "first false alarm"], rows)]
    for r, records in runs:
        out.append(f'<h3 id="case-{a(r.case.name)}">{t(r.case.name)}</h3><p>{t(r.case.description)} '
                   f"Source: <code>{t(r.case.trace or r.case.scenario)}</code>.</p>")
        if r.messages:
            out.append("<ul>" + "".join(f"<li>{t(m)}</li>" for m in r.messages) + "</ul>")
        out.append(f'<figure>{plot(r, records)}<figcaption>P(ok) of every health node (culprits drawn thicker); '
                   "dashed: threshold; red: onset; orange: deadline; circles: detections.</figcaption></figure>")
    return "\n".join(out)
