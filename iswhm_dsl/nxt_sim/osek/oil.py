"""OIL reader for nxtOSEK task sets: CPU/OS blocks, TASK, RESOURCE, COUNTER, ALARM, EVENT.

Reads the subset of OIL 2.5 that nxtOSEK applications use (see docs/simulator.md) and is tolerant of
what real samples contain: ``#include`` lines, ``/* */`` and ``//`` comments, ``OIL_VERSION``, whole
``IMPLEMENTATION`` blocks (skipped), descriptions (``: "text"``), hex numbers, unknown objects (ISR,
APPMODE, MESSAGE, COM, ...) and unknown attributes (kept, not interpreted), a missing ``;`` after
``}``, and C text after the CPU block (ignored with a warning). Errors are :class:`SpecError` with
codes E600-E607 and the path:line:col of the offending token.

>>> cfg = parse('CPU c { OS o {}; TASK T { PRIORITY = 1; SCHEDULE = FULL; ACTIVATION = 1; '
...             'AUTOSTART = FALSE; STACKSIZE = 512; }; };', "x.oil")
>>> cfg.tasks["T"].priority, cfg.tasks["T"].preemptive
(1, True)
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from iswhm_dsl.errors import Diagnostic, Span, SpecError, warning
from iswhm_dsl.io import read_text

# ---------------------------------------------------------------------------------------------
# Tokens


@dataclass(frozen=True)
class Token:
    kind: str  # IDENT NUMBER STRING PUNCT OTHER EOF
    text: str
    line: int
    col: int


_TOKEN_RE = re.compile(
    r"""
    (?P<ws>[ \t\f\v]+)
  | (?P<nl>\n)
  | (?P<lcomment>//[^\n]*)
  | (?P<bcomment>/\*)
  | (?P<directive>\#[^\n]*)
  | (?P<string>")
  | (?P<number>0[xX][0-9a-fA-F]+|[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)
  | (?P<ident>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<punct>[{}=;:\[\],.])
  | (?P<other>.)
    """,
    re.VERBOSE,
)


def tokenize(text: str, path: str) -> tuple[list[Token], list[Diagnostic]]:
    """Tokens of an OIL text with 1-based line/column; comments and # lines are dropped."""
    tokens: list[Token] = []
    notes: list[Diagnostic] = []
    pos, line, line_start, n = 0, 1, 0, len(text)
    while pos < n:
        m = _TOKEN_RE.match(text, pos)
        assert m is not None  # the "other" alternative matches any character
        kind = m.lastgroup
        col = pos - line_start + 1
        if kind == "nl":
            line += 1
            line_start = m.end()
            pos = m.end()
            continue
        if kind in ("ws", "lcomment"):
            pos = m.end()
            continue
        if kind == "directive":
            if col != 1 and text[line_start:pos].strip():
                raise SpecError.at("E600", "'#' is only allowed at the start of a line (#include)",
                                   Span(path, line, col))
            pos = m.end()
            continue
        if kind == "bcomment":
            end = text.find("*/", pos + 2)
            if end < 0:
                raise SpecError.at("E601", "comment '/*' is never closed", Span(path, line, col),
                                   "add '*/'")
            chunk = text[pos:end + 2]
            nls = chunk.count("\n")
            if nls:
                line += nls
                line_start = pos + chunk.rfind("\n") + 1
            pos = end + 2
            continue
        if kind == "string":
            end = pos + 1
            while end < n and text[end] != '"':
                if text[end] == "\n":
                    break
                end += 1
            if end >= n or text[end] != '"':
                raise SpecError.at("E601", "string is never closed on its line", Span(path, line, col),
                                   'add the closing \'"\'')
            tokens.append(Token("STRING", text[pos + 1:end], line, col))
            pos = end + 1
            continue
        tokens.append(Token(kind.upper(), m.group(), line, col))
        pos = m.end()
    tokens.append(Token("EOF", "", line, pos - line_start + 1))
    return tokens, notes


# ---------------------------------------------------------------------------------------------
# Generic tree: objects with parameters, parameters with optional sub-parameters


@dataclass
class Param:
    name: str
    value: str
    value_kind: str  # IDENT NUMBER STRING
    span: Span
    children: list["Param"] = field(default_factory=list)


@dataclass
class OilObject:
    kind: str
    name: str
    span: Span
    params: list[Param] = field(default_factory=list)


@dataclass
class OilTree:
    cpu_name: str
    cpu_span: Span
    objects: list[OilObject]
    version: str = ""
    warnings: list[Diagnostic] = field(default_factory=list)


class _Cursor:
    def __init__(self, tokens: list[Token], path: str):
        self.tokens, self.i, self.path = tokens, 0, path

    def peek(self, k: int = 0) -> Token:
        return self.tokens[min(self.i + k, len(self.tokens) - 1)]

    def next(self) -> Token:
        tok = self.peek()
        self.i = min(self.i + 1, len(self.tokens) - 1)
        return tok

    def span(self, tok: Token) -> Span:
        return Span(self.path, tok.line, tok.col)

    def fail(self, tok: Token, what: str, hint: str = "") -> SpecError:
        got = "end of file" if tok.kind == "EOF" else repr(tok.text)
        return SpecError.at("E600", f"expected {what}, found {got}", self.span(tok), hint)

    def expect_ident(self, what: str) -> Token:
        tok = self.next()
        if tok.kind != "IDENT":
            raise self.fail(tok, what)
        return tok

    def expect(self, text: str, hint: str = "") -> Token:
        tok = self.next()
        if tok.text != text or tok.kind not in ("PUNCT",):
            raise self.fail(tok, f"'{text}'", hint)
        return tok

    def at(self, text: str) -> bool:
        tok = self.peek()
        return tok.kind == "PUNCT" and tok.text == text

    def skip_description(self) -> None:
        if self.at(":"):
            self.next()
            tok = self.next()
            if tok.kind != "STRING":
                raise self.fail(tok, 'a description string after ":"')

    def end_item(self, hint: str) -> None:
        """An item ends with ';' (tolerated missing after a closing brace)."""
        self.skip_description()
        if self.at(";"):
            self.next()
            return
        raise self.fail(self.peek(), "';'", hint)

    def end_block(self) -> None:
        self.skip_description()
        if self.at(";"):
            self.next()

    def skip_balanced_block(self, opener: Token) -> None:
        """Skip from just after '{' to just after its matching '}' (used for IMPLEMENTATION)."""
        depth = 1
        while depth:
            tok = self.next()
            if tok.kind == "EOF":
                raise SpecError.at("E600", "block is never closed: missing '}'", self.span(opener))
            if tok.kind == "PUNCT" and tok.text == "{":
                depth += 1
            elif tok.kind == "PUNCT" and tok.text == "}":
                depth -= 1


def parse_tree(text: str, path: str) -> OilTree:
    """The generic object tree of an OIL file (no meaning attached yet)."""
    tokens, notes = tokenize(text, path)
    cur = _Cursor(tokens, path)
    warnings = list(notes)
    version = ""
    tree: OilTree | None = None
    while cur.peek().kind != "EOF":
        tok = cur.peek()
        if tok.kind == "IDENT" and tok.text == "OIL_VERSION":
            cur.next()
            cur.expect("=")
            v = cur.next()
            if v.kind != "STRING":
                raise cur.fail(v, 'a version string such as "2.5"')
            version = v.text
            cur.end_item("end OIL_VERSION with ';'")
        elif tok.kind == "IDENT" and tok.text == "IMPLEMENTATION":
            cur.next()
            cur.expect_ident("an implementation name")
            opener = cur.expect("{")
            cur.skip_balanced_block(opener)
            cur.end_block()
        elif tok.kind == "IDENT" and tok.text == "CPU" and tree is None:
            tree = _parse_cpu(cur)
            tree.version = version
        elif tree is not None:
            warnings.append(warning("W607", "text after the CPU block is not OIL and is ignored",
                                    cur.span(tok)))
            break
        else:
            raise cur.fail(tok, "OIL_VERSION, IMPLEMENTATION or CPU")
    if tree is None:
        raise SpecError.at("E607", "no CPU block: an OIL application is 'CPU name { ... };'",
                           Span(path, 1, 1))
    tree.warnings = warnings + tree.warnings
    return tree


def _parse_cpu(cur: _Cursor) -> OilTree:
    cpu_tok = cur.next()
    name = cur.expect_ident("the CPU name")
    cur.expect("{", "a CPU block reads 'CPU name { ... };'")
    tree = OilTree(name.text, cur.span(cpu_tok), [])
    # Explicit stack of open blocks: ("cpu", None) or ("params", list-to-fill, opener token).
    stack: list[tuple[str, list, Token]] = [("cpu", tree.objects, cpu_tok)]
    while stack:
        level, items, opener = stack[-1]
        tok = cur.peek()
        if tok.kind == "EOF":
            raise SpecError.at("E600", "block opened here is never closed: missing '}'",
                               cur.span(opener))
        if cur.at("}"):
            cur.next()
            stack.pop()
            cur.end_block()
            continue
        if cur.at(";"):  # stray empty statement, tolerated
            cur.next()
            continue
        if level == "cpu":
            kind = cur.expect_ident("an object such as TASK, ALARM, RESOURCE, COUNTER or '}'")
            oname = cur.expect_ident(f"the name of the {kind.text}")
            obj = OilObject(kind.text, oname.text, cur.span(oname))
            items.append(obj)
            if cur.at("{"):
                brace = cur.next()
                stack.append(("params", obj.params, brace))
            else:
                cur.end_item(f"end '{kind.text} {oname.text}' with ';' or give a '{{ ... }}' body")
            continue
        pname = cur.expect_ident("an attribute name or '}'")
        if cur.at("["):  # IMPLEMENTATION-style index, e.g. RESOURCE[] -- tolerated
            cur.next()
            cur.expect("]")
        cur.expect("=", f"an attribute reads '{pname.text} = value;'")
        val = cur.next()
        if val.kind not in ("IDENT", "NUMBER", "STRING"):
            raise cur.fail(val, f"a value for {pname.text}")
        param = Param(pname.text, val.text, val.kind, cur.span(pname))
        items.append(param)
        if cur.at("{"):
            brace = cur.next()
            stack.append(("params", param.children, brace))
        else:
            cur.end_item(f"end '{pname.text} = {val.text}' with ';'")
    return tree


# ---------------------------------------------------------------------------------------------
# Meaning: the task set


@dataclass(frozen=True)
class OilTask:
    name: str
    priority: int
    preemptive: bool  # SCHEDULE = FULL
    activation: int
    autostart: bool
    appmodes: tuple[str, ...]
    stacksize: int
    resources: tuple[str, ...]
    events: tuple[str, ...]
    span: Span


@dataclass(frozen=True)
class OilResource:
    name: str
    property: str  # STANDARD | LINKED | INTERNAL
    linked_to: str
    span: Span


@dataclass(frozen=True)
class OilCounter:
    name: str
    mincycle: int
    maxallowedvalue: int
    ticksperbase: int
    span: Span


@dataclass(frozen=True)
class OilAlarm:
    name: str
    counter: str
    action: str  # ACTIVATETASK | SETEVENT | ALARMCALLBACK
    task: str
    event: str
    autostart: bool
    alarmtime: int
    cycletime: int
    appmodes: tuple[str, ...]
    span: Span


@dataclass(frozen=True)
class OilEvent:
    name: str
    mask: str
    span: Span


@dataclass
class OilConfig:
    """A task set as the simulator needs it. Objects keep file order."""

    path: str
    cpu: str
    os_name: str
    os_attrs: dict[str, str]
    appmodes: tuple[str, ...]
    tasks: dict[str, OilTask]
    resources: dict[str, OilResource]
    counters: dict[str, OilCounter]
    alarms: dict[str, OilAlarm]
    events: dict[str, OilEvent]
    warnings: list[Diagnostic] = field(default_factory=list)

    def users(self, resource: str) -> tuple[str, ...]:
        return tuple(t.name for t in self.tasks.values() if resource in t.resources)

    @property
    def uses_res_scheduler(self) -> bool:
        return self.os_attrs.get("USERESSCHEDULER") == "TRUE"

    def ceiling(self, resource: str) -> int:
        """OSEK ceiling priority: the highest priority of the tasks that declare the resource
        (RES_SCHEDULER, when USERESSCHEDULER = TRUE, has the highest priority of all tasks)."""
        if resource == RES_SCHEDULER and self.uses_res_scheduler:
            return max(t.priority for t in self.tasks.values())
        prios = [self.tasks[t].priority for t in self.users(resource)]
        return max(prios) if prios else -1

    def ceilings(self) -> dict[str, int]:
        out = {r: self.ceiling(r) for r in self.resources}
        if self.uses_res_scheduler:
            out[RES_SCHEDULER] = self.ceiling(RES_SCHEDULER)
        return out

    def event_masks(self) -> dict[str, int]:
        """Bit mask of every EVENT: the given MASK, or (AUTO) the lowest bit no explicit mask uses."""
        taken = 0
        for e in self.events.values():
            if e.mask != "AUTO":
                taken |= int(e.mask)
        out, bit = {}, 1
        for e in self.events.values():
            if e.mask != "AUTO":
                out[e.name] = int(e.mask)
                continue
            while taken & bit:
                bit <<= 1
            out[e.name] = bit
            taken |= bit
        return out

    def period_ticks(self, task: str) -> int | None:
        """Cycle time (counter ticks) of the first cyclic autostart alarm that activates ``task``."""
        for a in self.alarms.values():
            if a.action == "ACTIVATETASK" and a.task == task and a.autostart and a.cycletime > 0:
                return a.cycletime
        return None


RES_SCHEDULER = "RES_SCHEDULER"
_INT_RE = re.compile(r"0[xX][0-9a-fA-F]+|[-+]?\d+")
_SINGLE_TASK_ATTRS = ("PRIORITY", "SCHEDULE", "ACTIVATION", "AUTOSTART", "STACKSIZE")


def _int(p: Param, path: str, lo: int | None = None, what: str = "") -> int:
    if p.value_kind != "NUMBER" or not _INT_RE.fullmatch(p.value):
        raise SpecError.at("E604", f"{p.name} must be an integer, not {p.value!r}", p.span)
    v = int(p.value, 16) if p.value.lower().startswith("0x") else int(p.value)
    if lo is not None and v < lo:
        raise SpecError.at("E606", f"{p.name} = {v} is out of range: it must be at least {lo}{what}",
                           p.span)
    return v


def _bool(p: Param) -> bool:
    if p.value not in ("TRUE", "FALSE"):
        raise SpecError.at("E604", f"{p.name} must be TRUE or FALSE, not {p.value!r}", p.span)
    return p.value == "TRUE"


def _enum(p: Param, allowed: tuple[str, ...]) -> str:
    if p.value not in allowed:
        raise SpecError.at("E604", f"{p.name} = {p.value} is not one of {', '.join(allowed)}", p.span)
    return p.value


def _single(obj: OilObject | Param, names: tuple[str, ...], params: list[Param]) -> dict[str, Param]:
    """Map attribute name -> its one occurrence; a second occurrence of a single-valued one is E602."""
    out: dict[str, Param] = {}
    for p in params:
        if p.name in names:
            if p.name in out:
                raise SpecError.at("E602", f"{p.name} is given twice in {obj.name}", p.span,
                                   f"first at {out[p.name].span}")
            out[p.name] = p
    return out


def _multi(params: list[Param], name: str) -> list[Param]:
    return [p for p in params if p.name == name]


def build_config(tree: OilTree, path: str) -> OilConfig:
    """Interpret the generic tree: typed objects, cross-references and ranges checked."""
    warnings = list(tree.warnings)
    seen: dict[tuple[str, str], OilObject] = {}
    os_name, os_attrs, appmodes = "", {}, []
    tasks, resources, counters, alarms, events = {}, {}, {}, {}, {}
    raw_tasks, raw_alarms = [], []
    for obj in tree.objects:
        key = (obj.kind, obj.name)
        if key in seen and obj.kind != "OS":
            raise SpecError.at("E602", f"{obj.kind} {obj.name} is defined twice", obj.span,
                               f"first at {seen[key].span}")
        seen[key] = obj
        if obj.kind == "OS":
            os_name = obj.name
            os_attrs.update({p.name: p.value for p in obj.params})
        elif obj.kind == "APPMODE":
            appmodes.append(obj.name)
        elif obj.kind == "TASK":
            raw_tasks.append(obj)
        elif obj.kind == "ALARM":
            raw_alarms.append(obj)
        elif obj.kind == "RESOURCE":
            one = _single(obj, ("RESOURCEPROPERTY",), obj.params)
            prop, linked = "STANDARD", ""
            if "RESOURCEPROPERTY" in one:
                p = one["RESOURCEPROPERTY"]
                prop = _enum(p, ("STANDARD", "LINKED", "INTERNAL"))
                if prop == "LINKED":
                    lk = _single(p, ("LINKEDRESOURCE",), p.children).get("LINKEDRESOURCE")
                    if lk is None:
                        raise SpecError.at("E603", f"LINKED resource {obj.name} needs LINKEDRESOURCE",
                                           p.span)
                    linked = lk.value
                if prop != "STANDARD":
                    warnings.append(warning("W608", f"{prop} resource {obj.name} is simulated as a "
                                            "STANDARD resource", p.span))
            resources[obj.name] = OilResource(obj.name, prop, linked, obj.span)
        elif obj.kind == "COUNTER":
            one = _single(obj, ("MINCYCLE", "MAXALLOWEDVALUE", "TICKSPERBASE"), obj.params)
            for req in ("MAXALLOWEDVALUE",):
                if req not in one:
                    raise SpecError.at("E603", f"COUNTER {obj.name} needs {req}", obj.span)
            mx = _int(one["MAXALLOWEDVALUE"], path, 1)
            mn = _int(one["MINCYCLE"], path, 1) if "MINCYCLE" in one else 1
            tb = _int(one["TICKSPERBASE"], path, 1) if "TICKSPERBASE" in one else 1
            if mn > mx:
                raise SpecError.at("E606", f"MINCYCLE = {mn} exceeds MAXALLOWEDVALUE = {mx}",
                                   one["MINCYCLE"].span)
            counters[obj.name] = OilCounter(obj.name, mn, mx, tb, obj.span)
        elif obj.kind == "EVENT":
            mp = _single(obj, ("MASK",), obj.params).get("MASK")
            mask = "AUTO" if mp is None or mp.value == "AUTO" else str(_int(mp, path, 1))
            events[obj.name] = OilEvent(obj.name, mask, obj.span)
        elif obj.kind == "ISR":
            warnings.append(warning("W608", f"ISR {obj.name} is not simulated (only the 1 ms system "
                                    "counter interrupt is)", obj.span))
        # other objects (MESSAGE, COM, NM, IPDU, ...) are accepted and ignored
    for obj in raw_tasks:
        tasks[obj.name] = _build_task(obj, path, resources, events, appmodes, warnings)
    for obj in raw_alarms:
        alarms[obj.name] = _build_alarm(obj, path, tasks, counters, events, appmodes, warnings)
    if not tasks:
        raise SpecError.at("E607", "the CPU block defines no TASK", tree.cpu_span)
    for r in resources.values():
        if not any(r.name in t.resources for t in tasks.values()):
            warnings.append(warning("W608", f"RESOURCE {r.name} is used by no TASK (no RESOURCE = "
                                    f"{r.name}; in any task), so its ceiling is undefined", r.span))
    return OilConfig(path, tree.cpu_name, os_name, os_attrs, tuple(appmodes), tasks, resources,
                     counters, alarms, events, warnings)


def _appmodes(p: Param, known: list[str]) -> tuple[str, ...]:
    modes = []
    for c in _multi(p.children, "APPMODE"):
        if known and c.value not in known:
            raise SpecError.at("E605", f"APPMODE {c.value} is not declared", c.span,
                               f"declared: {', '.join(known)}")
        modes.append(c.value)
    return tuple(modes)


def _build_task(obj: OilObject, path: str, resources: dict, events: dict, appmodes: list[str],
                warnings: list[Diagnostic]) -> OilTask:
    one = _single(obj, _SINGLE_TASK_ATTRS, obj.params)
    if "PRIORITY" not in one:
        raise SpecError.at("E603", f"TASK {obj.name} needs PRIORITY", obj.span,
                           "add 'PRIORITY = n;' (a larger number is a higher priority)")
    prio = _int(one["PRIORITY"], path, 0)
    preemptive = True
    if "SCHEDULE" in one:
        preemptive = _enum(one["SCHEDULE"], ("FULL", "NON")) == "FULL"
    activation = _int(one["ACTIVATION"], path, 1) if "ACTIVATION" in one else 1
    autostart, modes = False, ()
    if "AUTOSTART" in one:
        autostart = _bool(one["AUTOSTART"])
        modes = _appmodes(one["AUTOSTART"], appmodes)
    stack = _int(one["STACKSIZE"], path, 1) if "STACKSIZE" in one else 512
    res = []
    for p in _multi(obj.params, "RESOURCE"):
        if p.value not in resources:
            raise SpecError.at("E605", f"TASK {obj.name} uses RESOURCE {p.value}, which is not "
                               "defined", p.span, f"add 'RESOURCE {p.value} {{ RESOURCEPROPERTY = "
                               "STANDARD; };'")
        if p.value not in res:
            res.append(p.value)
    evs = []
    for p in _multi(obj.params, "EVENT"):
        if p.value not in events:
            raise SpecError.at("E605", f"TASK {obj.name} uses EVENT {p.value}, which is not defined",
                               p.span)
        evs.append(p.value)
    if evs and activation > 1:
        raise SpecError.at("E606", f"TASK {obj.name} has events (an extended task) and ACTIVATION = "
                           f"{activation}; OSEK allows extended tasks one activation",
                           one["ACTIVATION"].span)
    return OilTask(obj.name, prio, preemptive, activation, autostart, modes, stack, tuple(res),
                   tuple(evs), obj.span)


def _build_alarm(obj: OilObject, path: str, tasks: dict, counters: dict, events: dict,
                 appmodes: list[str], warnings: list[Diagnostic]) -> OilAlarm:
    one = _single(obj, ("COUNTER", "ACTION", "AUTOSTART"), obj.params)
    for req in ("COUNTER", "ACTION"):
        if req not in one:
            raise SpecError.at("E603", f"ALARM {obj.name} needs {req}", obj.span)
    cp = one["COUNTER"]
    if cp.value not in counters:
        raise SpecError.at("E605", f"ALARM {obj.name} uses COUNTER {cp.value}, which is not defined",
                           cp.span, f"add 'COUNTER {cp.value} {{ MINCYCLE = 1; MAXALLOWEDVALUE = "
                           "10000; TICKSPERBASE = 1; };'")
    counter = counters[cp.value]
    ap = one["ACTION"]
    action = _enum(ap, ("ACTIVATETASK", "SETEVENT", "ALARMCALLBACK"))
    task = event = ""
    sub = _single(ap, ("TASK", "EVENT", "ALARMCALLBACKNAME"), ap.children)
    if action in ("ACTIVATETASK", "SETEVENT"):
        if "TASK" not in sub:
            raise SpecError.at("E603", f"ACTION = {action} of ALARM {obj.name} needs TASK", ap.span,
                               "write 'ACTION = ACTIVATETASK { TASK = name; };'")
        task = sub["TASK"].value
        if task not in tasks:
            raise SpecError.at("E605", f"ALARM {obj.name} activates TASK {task}, which is not "
                               "defined", sub["TASK"].span)
    if action == "SETEVENT":
        if "EVENT" not in sub or sub["EVENT"].value not in events:
            raise SpecError.at("E605", f"SETEVENT of ALARM {obj.name} needs a defined EVENT", ap.span)
        event = sub["EVENT"].value
    if action == "ALARMCALLBACK":
        warnings.append(warning("W608", f"ALARM {obj.name}: ACTION = ALARMCALLBACK is not simulated",
                                ap.span))
    if action == "SETEVENT" and event not in tasks[task].events:
        raise SpecError.at("E605", f"ALARM {obj.name} sets EVENT {event}, which TASK {task} does not "
                           "declare", ap.span, f"add 'EVENT = {event};' to TASK {task}")
    autostart, alarmtime, cycletime, modes = False, 0, 0, ()
    if "AUTOSTART" in one:
        asp = one["AUTOSTART"]
        autostart = _bool(asp)
        if autostart:
            at = _single(asp, ("ALARMTIME", "CYCLETIME"), asp.children)
            if "ALARMTIME" not in at:
                raise SpecError.at("E603", f"AUTOSTART = TRUE of ALARM {obj.name} needs ALARMTIME",
                                   asp.span, "write 'AUTOSTART = TRUE { ALARMTIME = 1; CYCLETIME = "
                                   "10; APPMODE = appmode1; };'")
            alarmtime = _int(at["ALARMTIME"], path, 0)
            cycletime = _int(at["CYCLETIME"], path, 0) if "CYCLETIME" in at else 0
            if alarmtime > counter.maxallowedvalue:
                raise SpecError.at("E606", f"ALARMTIME = {alarmtime} exceeds MAXALLOWEDVALUE = "
                                   f"{counter.maxallowedvalue} of COUNTER {counter.name}",
                                   at["ALARMTIME"].span)
            if cycletime and not counter.mincycle <= cycletime <= counter.maxallowedvalue:
                raise SpecError.at("E606", f"CYCLETIME = {cycletime} must be 0 or within [MINCYCLE, "
                                   f"MAXALLOWEDVALUE] = [{counter.mincycle}, "
                                   f"{counter.maxallowedvalue}] of COUNTER {counter.name}",
                                   at["CYCLETIME"].span)
            if alarmtime == 0:
                warnings.append(warning("W609", f"ALARM {obj.name}: ALARMTIME = 0 is simulated as the "
                                        "first counter tick", at["ALARMTIME"].span))
                alarmtime = 1
            modes = _appmodes(asp, appmodes)
    return OilAlarm(obj.name, counter.name, action, task, event, autostart, alarmtime, cycletime,
                    modes, obj.span)


def parse(text: str, path: str = "<oil>") -> OilConfig:
    """Parse OIL text into an :class:`OilConfig` (raises SpecError E600-E607)."""
    return build_config(parse_tree(text, path), path)


def load(path) -> OilConfig:
    """Read and parse an OIL file."""
    return parse(read_text(path), str(path))
