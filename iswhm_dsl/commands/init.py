"""``iswhm init NAME``: write a starter project NAME/ that passes ``check``, ``verify`` and ``test`` as written.

NAME/NAME.yaml is a small health model with one module used twice, a sensor template, evidence
mappings and a flight rule; NAME/traces/right_wheel_stuck.csv a signal trace of a fault and
NAME/cases/right_wheel_stuck.yaml the diagnosis case that expects it (docs/diagnosis-tests.md).
The files are written all or nothing; an existing non-empty NAME is refused (E010).
"""
from __future__ import annotations

import argparse
import re

SPEC = """\
iswhm: 1
model: @NAME@
description: "Starter health model (iswhm init): two wheels from one module, a drive command."
# What is here (docs/spec-format.md): a module (`wheel`) used twice (instances left and right), a
# sensor template (`sensor: {reads: speed, noise: ...}`), evidence mappings (`evidence:` turns the
# integer signals drive_cmd, rpm_left, rpm_right into states) and a flight rule. Try:
#   iswhm check @NAME@/@NAME@.yaml      iswhm verify @NAME@/@NAME@.yaml
#   iswhm test @NAME@/cases/*.yaml      iswhm replay @NAME@/@NAME@.yaml @NAME@/traces/right_wheel_stuck.csv

modules:
  wheel:
    params: {tag: null, prior: [0.98, 0.02]}     # ok, failed
    ports: [drive]
    variables:
      health:
        kind: HEALTH
        states: [ok, failed]
        prior: ${prior}
      speed:
        kind: STATUS
        states: [stopped, turning]
        parents: [drive, health]
        cpt:
          "off, *":       [0.99, 0.01]
          "on, ok":       [0.005, 0.995]
          "on, failed":   [0.9, 0.1]
      tach:
        kind: SENSOR
        evidence: {signal: "rpm_${tag}", window: {avg: 5}, thresholds: [100], hysteresis: 10}
        sensor: {reads: speed, noise: 0.01}

variables:
  Cmd_drive:
    kind: CMD
    states: [off, on]
    evidence: {signal: drive_cmd, window: {max: 5}, thresholds: [1]}
    prior: [0.5, 0.5]

instances:
  left:
    module: wheel
    args: {tag: left}
    ports: {drive: Cmd_drive}
  right:
    module: wheel
    args: {tag: right}
    ports: {drive: Cmd_drive}

rules:
  wheels_turn_together:
    if: "left.tach == turning"
    then: "right.tach == turning"
    weight: 0.9
"""

CASE = """\
# Diagnosis case (docs/diagnosis-tests.md): run with `iswhm test`.
case: right_wheel_stuck
description: "The right wheel stops turning at t = 10 s while the rover drives."
spec: ../@NAME@.yaml
trace: ../traces/right_wheel_stuck.csv
period_ms: 500
expect:
  culprits: ["right.health"]
  onset_ms: 10000
  within_ms: 3000
  healthy: [{from_ms: 0, to_ms: 9999}]
"""


def trace_csv() -> str:
    """The rover drives from t = 0; the right wheel stops turning at t = 10 s (rows every 100 ms)."""
    rows = ["# iswhm init: the rover drives; the right wheel stops turning at t = 10 s",
            "t_ms,drive_cmd,rpm_left,rpm_right"]
    rows += [f"{t},1,300,{300 if t < 10000 else 0}" for t in range(0, 20000, 100)]
    return "\n".join(rows) + "\n"


def files(name: str) -> dict[str, str]:
    return {f"{name}.yaml": SPEC.replace("@NAME@", name), "cases/right_wheel_stuck.yaml": CASE.replace("@NAME@", name),
            "traces/right_wheel_stuck.csv": trace_csv()}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("init", help="write a starter spec, trace and diagnosis case into NAME/",
                       description="Write NAME/NAME.yaml (a starter health model), a signal trace and a "
                                   "diagnosis case; they pass check, verify and test as written.")
    p.add_argument("name", metavar="NAME", help="project directory and model name (letters, digits, _)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from iswhm_dsl.errors import IswhmError, Span
    from iswhm_dsl.io import atomic_write_dir

    path = Path(args.name)
    name = path.name
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise IswhmError.at("E010", f"init: {name!r} is not a model name", Span(args.name),
                            "use letters, digits and _ (starting with a letter)")
    if path.exists() and (not path.is_dir() or any(path.iterdir())):
        raise IswhmError.at("E010", f"init: {args.name} already exists and is not empty", Span(args.name),
                            "pick another NAME or remove it")
    atomic_write_dir(path, files(name))
    print(f"wrote {args.name}/: {name}.yaml, cases/right_wheel_stuck.yaml, traces/right_wheel_stuck.csv")
    print(f"next: iswhm check {args.name}/{name}.yaml && iswhm verify {args.name}/{name}.yaml "
          f"&& iswhm test {args.name}/cases/*.yaml")
    return 0
