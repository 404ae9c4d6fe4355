"""The OIL reader: nxtOSEK files (rover task set, a tolerant sample) and located errors."""
from __future__ import annotations

from pathlib import Path

import pytest

from iswhm_dsl.errors import SpecError
from iswhm_dsl.nxt_sim.osek.oil import load, parse

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parents[1] / "fixtures"


def test_rover_task_set():
    cfg = load(ROOT / "specs" / "rover" / "rover.oil")
    assert cfg.cpu == "ATMEL_AT91SAM7S256" and cfg.os_name == "LEJOS_OSEK"
    assert list(cfg.tasks) == ["TaskSensor", "TaskComm", "TaskControl", "TaskLog", "TaskISWHM"]
    prios = {n: t.priority for n, t in cfg.tasks.items()}
    assert prios["TaskSensor"] > prios["TaskControl"] > prios["TaskLog"] > prios["TaskISWHM"]
    periods = {n: cfg.period_ticks(n) for n in cfg.tasks}
    assert periods == {"TaskSensor": 10, "TaskComm": 10, "TaskControl": 20, "TaskLog": 200,
                       "TaskISWHM": 500}
    # ceiling = highest priority among the declared users, computed by hand here
    for res in cfg.resources:
        users = [t.priority for t in cfg.tasks.values() if res in t.resources]
        assert cfg.ceiling(res) == max(users)
    assert not cfg.warnings


def test_tolerant_sample():
    cfg = load(HERE / "oil" / "nxtosek_tolerant.oil")
    init, t1, t2 = cfg.tasks["TaskInit"], cfg.tasks["Task1"], cfg.tasks["Task2"]
    assert (init.priority, init.preemptive, init.autostart, init.appmodes) == (10, False, True,
                                                                               ("appmode1",))
    assert (t1.priority, t1.activation, t1.stacksize, t1.resources, t1.events) == (2, 3, 512,
                                                                                   ("Res1",), ())
    assert cfg.tasks["TaskWait"].events == ("Ev1", "Ev2")
    assert cfg.event_masks() == {"Ev1": 2, "Ev2": 1}  # AUTO takes the lowest free bit
    w = cfg.alarms["wake"]
    assert (w.action, w.task, w.event, w.autostart) == ("SETEVENT", "TaskWait", "Ev1", False)
    assert (t2.preemptive, t2.activation, t2.stacksize, t2.autostart) == (True, 1, 512, False)
    a = cfg.alarms["cyclic_alarm1"]
    assert (a.counter, a.task, a.autostart, a.alarmtime, a.cycletime, a.appmodes) == \
        ("SysTimerCnt", "Task1", True, 1, 50, ("appmode1",))
    assert not cfg.alarms["oneshot"].autostart
    assert cfg.appmodes == ("appmode1", "appmode2")
    assert cfg.counters["SysTimerCnt"].maxallowedvalue == 10000
    assert cfg.ceiling("Res1") == 2
    codes = sorted(w.code for w in cfg.warnings)
    assert codes == ["W607", "W608"]  # trailing C text; the ISR
    trailing = [w for w in cfg.warnings if w.code == "W607"][0]
    assert trailing.span.line == 88


BASE = """CPU c {{
  OS o {{ STATUS = EXTENDED; }};
  RESOURCE R {{ RESOURCEPROPERTY = STANDARD; }};
  COUNTER C {{ MINCYCLE = 1; MAXALLOWEDVALUE = 100; TICKSPERBASE = 1; }};
{body}
}};
"""


@pytest.mark.parametrize("body, code, line, col", [
    ("  TASK T { PRIORITY = 1 };", "E600", 5, 25),                         # missing ';'
    ("  TASK T { PRIORITY = 1; SCHEDULE = MAYBE; };", "E604", 5, 26),      # bad enum
    ("  TASK T { SCHEDULE = FULL; };", "E603", 5, 8),                       # no PRIORITY
    ("  TASK T { PRIORITY = -1; };", "E606", 5, 12),                        # out of range
    ("  TASK T { PRIORITY = 1; ACTIVATION = 0; };", "E606", 5, 26),
    ("  TASK T { PRIORITY = 1.5; };", "E604", 5, 12),
    ("  TASK T { PRIORITY = 1; PRIORITY = 2; };", "E602", 5, 26),          # twice
    ("  TASK T { PRIORITY = 1; };\n  TASK T { PRIORITY = 2; };", "E602", 6, 8),
    ("  TASK T { PRIORITY = 1; RESOURCE = Nope; };", "E605", 5, 26),        # undefined resource
    ("  TASK T { PRIORITY = 1; AUTOSTART = YES; };", "E604", 5, 26),
    ("  TASK T { PRIORITY = 1; };\n  ALARM A { COUNTER = X; ACTION = ACTIVATETASK { TASK = T; }; };",
     "E605", 6, 13),
    ("  TASK T { PRIORITY = 1; };\n  ALARM A { COUNTER = C; ACTION = ACTIVATETASK { TASK = U; }; };",
     "E605", 6, 50),
    ("  TASK T { PRIORITY = 1; };\n  ALARM A { COUNTER = C; ACTION = ACTIVATETASK { TASK = T; }; "
     "AUTOSTART = TRUE { ALARMTIME = 500; CYCLETIME = 10; }; };", "E606", 6, 82),
    ("  TASK T { PRIORITY = 1; };\n  ALARM A { COUNTER = C; ACTION = ACTIVATETASK { TASK = T; }; "
     "AUTOSTART = TRUE { CYCLETIME = 10; }; };", "E603", 6, 63),
    ("  TASK T { PRIORITY = 1; }; /* never closed", "E601", 5, 29),
    ("  TASK T { PRIORITY = 1; ", "E600", 1, 1),   # unclosed brace: the CPU block is left open
    ("", "E607", 1, 1),                                                    # no TASK
])
def test_errors_are_located(body, code, line, col):
    text = BASE.format(body=body)
    with pytest.raises(SpecError) as info:
        parse(text, "bad.oil")
    err = info.value
    assert err.code == code, err.format()
    assert (err.span.path, err.span.line, err.span.col) == ("bad.oil", line, col), err.format()
    assert err.format().startswith(f"bad.oil:{line}:{col}: error[{code}]")


def test_no_cpu_block():
    with pytest.raises(SpecError) as info:
        parse('OIL_VERSION = "2.5";\n', "x.oil")
    assert info.value.code == "E607"
    with pytest.raises(SpecError) as info:
        parse("TASK T { PRIORITY = 1; };", "x.oil")
    assert info.value.code == "E600"


def test_alarmtime_zero_warns_and_fires_first_tick():
    text = BASE.format(body="  TASK T { PRIORITY = 1; };\n  ALARM A { COUNTER = C; ACTION = "
                       "ACTIVATETASK { TASK = T; }; AUTOSTART = TRUE { ALARMTIME = 0; CYCLETIME = 5;"
                       " }; };")
    cfg = parse(text, "z.oil")
    assert cfg.alarms["A"].alarmtime == 1
    assert [w.code for w in cfg.warnings if w.code.startswith("W609")] == ["W609"]


def test_docstring_example():
    import doctest

    import iswhm_dsl.nxt_sim.osek.oil as module

    result = doctest.testmod(module)
    assert result.attempted == 2 and result.failed == 0


def test_mutated_files_give_located_errors_not_tracebacks():
    """Seeded fuzzing: every corruption of the rover OIL file either parses or is a SpecError."""
    import random

    text = (ROOT / "specs" / "rover" / "rover.oil").read_text()
    pieces = ["{", "}", ";", "=", "/*", "*/", '"', "#", "TASK", "PRIORITY", "0x", "-", ":", "\n",
              "AUTOSTART = TRUE {", "RESOURCE = Nope;", "ALARMTIME = 99999;", "ü", "\x00"]
    rng = random.Random(314)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(400):
        chars = list(text)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(chars))
            op = rng.random()
            if op < 0.4:
                del chars[i:i + rng.randint(1, 12)]
            elif op < 0.8:
                chars.insert(i, rng.choice(pieces))
            else:
                chars[i] = rng.choice(pieces)
        mutated = "".join(chars)
        try:
            parse(mutated, "fuzz.oil")
            outcomes["ok"] += 1
        except SpecError as exc:
            outcomes["error"] += 1
            assert exc.code.startswith("E6") and exc.span is not None and exc.span.path == "fuzz.oil"
    assert outcomes["ok"] > 20 and outcomes["error"] > 100
