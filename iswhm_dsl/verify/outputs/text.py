"""Human output: findings grouped by check, then one summary line."""
from __future__ import annotations

from iswhm_dsl.verify.pipeline import Report


def render(report: Report, timings: bool = False, show_notes: bool = True) -> str:
    lines = [f"iswhm verify {report.spec}", f"  circuit: {report.circuit}"]
    for r in report.results:
        when = f" ({r.seconds:.2f} s)" if timings else ""
        status = r.status.upper() if r.status != "passed" else "passed"
        if r.status == "passed" and report.strict and r.count("warning"):
            status = "FAILED (strict: warnings)"
        head = f"[{r.name}] {r.title}: {status}{when}"
        if r.reason:
            head += f" - {r.reason}"
        lines.append(head)
        for f in r.findings:
            if f.severity == "note" and not show_notes:
                continue
            lines.append("  " + f.format(report.spec))
    t = report.totals()
    failed = sum(1 for r in report.results if r.status != "skipped" and report.check_failed(r))
    skipped = sum(1 for r in report.results if r.status == "skipped")
    passed = len(report.results) - failed - skipped
    verdict = "PASSED" if report.passed and not report.unusable_input else "FAILED"
    why = ""
    if report.unusable_input:
        why = "; the spec could not be used (exit 2)"
    elif report.strict and report.strict_failures():
        why = f"; --strict: {report.strict_failures()} warning(s) fail the run"
    lines.append(f"{verdict}: {len(report.results)} checks ({passed} passed, {failed} failed, "
                 f"{skipped} skipped); {t['error']} error(s), {t['warning']} warning(s), "
                 f"{t['note']} note(s)" + (" [strict]" if report.strict else "") + why)
    return "\n".join(lines) + "\n"
