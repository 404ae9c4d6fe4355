"""JUnit XML: one <testsuite> per check, one <testcase> per rule of that check.

A testcase fails when a finding of its rule fails the run (an error, or a warning under --strict);
its <failure> carries the first finding as ``message`` and all of them as text. Passing findings
(warnings, notes) go to the testcase's <system-out>. A skipped check marks its testcases <skipped>.
This is the common layout Jenkins, GitLab and GitHub test-report viewers read.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from iswhm_dsl.verify.pipeline import Report


def _time(seconds: float, timings: bool) -> str:
    return f"{seconds:.3f}" if timings else "0"


def render(report: Report, timings: bool = False) -> str:
    root = ET.Element("testsuites", name="iswhm verify")
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    for k, r in enumerate(report.results):
        suite = ET.SubElement(root, "testsuite", name=f"iswhm.{r.name}", id=str(k), package="iswhm.verify")
        counts = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
        props = ET.SubElement(suite, "properties")
        ET.SubElement(props, "property", name="title", value=r.title)
        ET.SubElement(props, "property", name="status", value=r.status)
        if r.reason:
            ET.SubElement(props, "property", name="reason", value=r.reason)
        for key in sorted(r.facts):          # scalar facts: method, trials, error probability, ...
            value = r.facts[key]
            if isinstance(value, (str, int, float, bool)) and not isinstance(value, type(None)):
                ET.SubElement(props, "property", name=f"fact.{key}", value=str(value))
        for rule in r.rules:
            counts["tests"] += 1
            case = ET.SubElement(suite, "testcase", name=f"{rule.code} {rule.title}",
                                 classname=f"iswhm.{r.name}", time=_time(r.seconds / max(len(r.rules), 1), timings))
            mine = [f for f in r.findings if f.code == rule.code]
            failing = [f for f in mine if report.failing(f)]
            if r.status == "skipped":
                ET.SubElement(case, "skipped", message=r.reason)
                counts["skipped"] += 1
            elif failing:
                fail = ET.SubElement(case, "failure", message=failing[0].format(), type=rule.code)
                fail.text = "\n".join(f.format() for f in failing)
                counts["failures"] += 1
            rest = [f for f in mine if not report.failing(f)]
            if rest:
                ET.SubElement(case, "system-out").text = "\n".join(f.format() for f in rest)
        for key, value in counts.items():
            suite.set(key, str(value))
            totals[key] += value
        suite.set("time", _time(r.seconds, timings))
        ET.SubElement(suite, "system-out").text = f"{r.name}: {r.status}" + (f" ({r.reason})" if r.reason else "")
        ET.SubElement(suite, "system-err").text = ""
    for key, value in totals.items():
        root.set(key, str(value))
    root.set("time", _time(sum(r.seconds for r in report.results), timings))
    ET.indent(root, space=" ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
