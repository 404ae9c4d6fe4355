"""Hostile simulator inputs: costs files, scenarios and OIL files that once crashed or were accepted.

Each case is (id, kind, file text, error code, line): ``kind`` says which command reads the file
(``costs``: ``iswhm schedule SMALL_OIL --costs FILE``, ``oil``: ``iswhm schedule FILE --costs ...``,
``scenario``: ``iswhm simulate FILE``). The expected outcome is written here, not derived from the
code under test: exit 2 and ``FILE:line:col: error[code]`` on stderr.
"""
from __future__ import annotations

SMALL_OIL = """\
CPU c {
  OS o { STATUS = EXTENDED; };
  APPMODE m {};
  RESOURCE R1 { RESOURCEPROPERTY = STANDARD; };
  COUNTER C { MINCYCLE = 1; MAXALLOWEDVALUE = 10000; TICKSPERBASE = 1; };
  TASK Hi { PRIORITY = 2; SCHEDULE = FULL; RESOURCE = R1; STACKSIZE = 512; };
  TASK Lo { PRIORITY = 1; SCHEDULE = FULL; RESOURCE = R1; STACKSIZE = 512; };
  ALARM aHi { COUNTER = C; ACTION = ACTIVATETASK { TASK = Hi; };
              AUTOSTART = TRUE { ALARMTIME = 1; CYCLETIME = 5; APPMODE = m; }; };
  ALARM aLo { COUNTER = C; ACTION = ACTIVATETASK { TASK = Lo; };
              AUTOSTART = TRUE { ALARMTIME = 1; CYCLETIME = 10; APPMODE = m; }; };
};
"""

SMALL_COSTS = """\
clock_hz: 48000000
tick_isr_us: 5
tasks:
  Hi: {body: [{compute_us: 100}, {resource: R1, body: [{compute_us: 20}]}]}
  Lo: {body: [{compute_us: 300}]}
"""


def _bomb() -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):  # 10^8 nodes after expansion from 9 short lines
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    return "\n".join(lines) + "\n" + SMALL_COSTS


def _oil(replace: str, by: str) -> str:
    assert replace in SMALL_OIL
    return SMALL_OIL.replace(replace, by)


SCENARIO = """\
scenario: hostile
world:
  seed: 3
  duration_ms: 3000
  commands: {{fwd_ms: 500, log: true}}
  {world_extra}
faults:
  - {fault}
expect:
  culprit: R_motor.health
"""


def _scenario(fault: str = "{kind: motor_blocked, onset_ms: 1000, side: R}", world_extra: str = "") -> str:
    return SCENARIO.format(fault=fault, world_extra=world_extra or "obstacle_cm: 240")


# line numbers: costs extra line = 6; scenario world_extra = 6, the fault = 8
CASES = [
    # --- the reproducers of the brief
    ("costs-alias-bomb", "costs", _bomb(), "E610", None),
    ("costs-deep-nesting", "costs", "tasks: " + "[" * 50_000 + "]" * 50_000 + "\n", "E610", 1),
    ("costs-python-tag", "costs", "clock_hz: !!python/name:os.system\n" + SMALL_COSTS.split("\n", 1)[1],
     "E610", 1),
    ("costs-huge-int", "costs", "clock_hz: 1" + "0" * 5000 + "\n" + SMALL_COSTS.split("\n", 1)[1], "E613", 1),
    ("oil-huge-priority", "oil", _oil("PRIORITY = 2;", "PRIORITY = 2" + "0" * 5000 + ";"), "E606", 6),
    ("oil-linkedresource-undefined", "oil",
     _oil("RESOURCE R1 { RESOURCEPROPERTY = STANDARD; };",
          "RESOURCE R1 { RESOURCEPROPERTY = LINKED { LINKEDRESOURCE = Nowhere; }; };"), "E605", 4),
    ("scenario-onset-inf", "scenario", _scenario("{kind: motor_blocked, onset_ms: inf, side: R}"), "E653", 8),
    ("scenario-rock-x-text", "scenario", _scenario(world_extra="rocks: [{x: abc, side: R}]"), "E653", 6),
    ("scenario-rock-side-q", "scenario", _scenario(world_extra="rocks: [{x: 0.5, side: Q}]"), "E653", 6),
    ("scenario-sand-side-q", "scenario", _scenario(world_extra="sand: [{x0: 0.5, x1: 0.9, side: Q}]"),
     "E653", 6),
    ("scenario-onset-after-end", "scenario", _scenario("{kind: motor_blocked, onset_ms: 5000, side: R}"),
     "E653", 8),
    # --- twenty more of our own
    ("costs-resource-list", "costs", SMALL_COSTS.replace("{resource: R1, body", "{resource: [R1], body"),
     "E613", 4),
    ("costs-resource-number", "costs",
     SMALL_COSTS.replace("{resource: R1, body", "{resource: 7, body"), "E614", 4),
    ("costs-period-zero", "costs", SMALL_COSTS.replace("Lo: {body", "Lo: {period_ms: 0, body"), "E613", 5),
    ("costs-clock-too-slow", "costs", SMALL_COSTS.replace("clock_hz: 48000000", "clock_hz: 1"), "E613", 1),
    ("costs-clock-not-whole-ticks", "costs", SMALL_COSTS.replace("clock_hz: 48000000", "clock_hz: 48000001"),
     "E613", 1),
    ("costs-isr-longer-than-tick", "costs", SMALL_COSTS.replace("tick_isr_us: 5", "tick_isr_us: 1000"),
     "E613", 2),
    ("costs-multi-document", "costs", SMALL_COSTS + "---\ntasks: {}\n", "E610", 6),
    ("costs-duplicate-key", "costs", SMALL_COSTS + "clock_hz: 1000000\n", "E610", 6),
    ("costs-float-huge", "costs", SMALL_COSTS.replace("compute_us: 300", "compute_us: 1e400"), "E613", 5),
    ("costs-nan", "costs", SMALL_COSTS.replace("compute_us: 300", "compute_us: .nan"), "E613", 5),
    ("costs-top-level-list", "costs", "[1, 2, 3]\n", "E613", 1),
    ("costs-invalid-utf8", "costs", b"tasks:\n  Hi: \xff\xfe\n", "E004", 2),
    ("oil-huge-mask", "oil", _oil("APPMODE m {};", "APPMODE m {};\n  EVENT E { MASK = 0x" + "f" * 200 + "; };"),
     "E606", 4),
    ("oil-deep-blocks", "oil", _oil("OS o { STATUS = EXTENDED; };",
                                    "OS o { X = A " + "{ Y = B " * 20_000 + "}; " * 20_000 + "};"), "E600", 2),
    ("oil-linkedresource-self", "oil",
     _oil("RESOURCE R1 { RESOURCEPROPERTY = STANDARD; };",
          "RESOURCE R1 { RESOURCEPROPERTY = LINKED { LINKEDRESOURCE = R1; }; };"), "E606", 4),
    ("scenario-axis-inf", "scenario", _scenario("{kind: motor_blocked, onset_ms: 1000, axis: 1e400}"),
     "E653", 8),
    ("scenario-axis-fraction", "scenario", _scenario("{kind: motor_blocked, onset_ms: 1000, axis: 1.5}"),
     "E653", 8),
    ("scenario-fault-duration-inf", "scenario",
     _scenario("{kind: motor_blocked, onset_ms: 1000, duration_ms: .inf}"), "E653", 8),
    ("scenario-rock-height-inf", "scenario", _scenario(world_extra="rocks: [{x: 0.5, height: .inf}]"),
     "E653", 6),
    ("scenario-sand-reversed", "scenario", _scenario(world_extra="sand: [{x0: 0.9, x1: 0.5}]"), "E653", 6),
    ("scenario-sand-mu-negative", "scenario", _scenario(world_extra="sand: [{x0: 0.5, x1: 0.9, mu: -1}]"),
     "E653", 6),
    ("scenario-idle-neutral-scalar", "scenario",
     _scenario().replace("culprit: R_motor.health", "culprit: R_motor.health\n  idle_neutral: Health_SW"),
     "E653", 11),
]
