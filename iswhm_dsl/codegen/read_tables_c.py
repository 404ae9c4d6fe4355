"""Reading a generated ``<model>_tables.c/.h`` back (for ``iswhm verify --tables``): :func:`parse_tables_c`
rebuilds the :class:`Tables`, refusing a file whose derived schedules are not its own; :func:`header_problems`
and :func:`lookup_word_problems` name where a file disagrees with its tables."""
from __future__ import annotations

import re

from iswhm_dsl.codegen.header import FORMAT
from iswhm_dsl.codegen.names import symbol_prefix
from iswhm_dsl.tables.layout import DERIVED_ARRAYS, LOOKUP_WORDS, Tables, same_word
from iswhm_dsl.targets.registry import get_target

_BANNER = re.compile(r"/\* (\S+): " + re.escape(FORMAT) + r" model=(\S+) target=(\S+)")
_ARRAY = re.compile(r"const\s+(\w+)\s+(\w+)\[(\d+)\]\s*=\s*\{(.*?)\};", re.S)
_SCALAR = re.compile(r"const\s+uint32_t\s+(\w+)_floor_raw\s*=\s*(\d+)u\s*;")
_INT = re.compile(r"^(-?\d+)u?$")
_DERIVATIVES = re.compile(r"/\* downward schedule: derivatives=(health|all) ")


class ParseError(ValueError):
    """The tables file does not have the generated layout; the message names the array and row."""


def parse_tables_c(text: str, var_names=(), var_states=(), check_words: bool = True) -> Tables:
    """Read a generated ``<model>_tables.c`` back into :class:`Tables` (raises :class:`ParseError`).
    The lookup words (lk_val, lk_none) are derived from the parameters: with ``check_words`` a file whose
    words are not the ones its own parameters give is refused; without, they are kept for
    :func:`lookup_word_problems` (the verifier checks the parameters against the certified circuit first,
    so a changed parameter is reported as itself, not as the lookups it changes)."""
    head = _BANNER.search(text)
    if not head:
        other = re.search(r"/\* \S+: (iswhm-tables/\d+) ", text)
        if other:
            raise ParseError(f"line 1: {other.group(1)} tables, this iswhm reads {FORMAT}: regenerate them with "
                             "`iswhm tables`")
        raise ParseError(f"line 1: not a generated tables file (no '{FORMAT}' banner)")
    model, target_name = head.group(2), head.group(3)
    try:
        target = get_target(target_name)
    except ValueError as exc:
        raise ParseError(f"line 1: {exc}") from None
    arrays: dict[str, list] = {}
    prefix = symbol_prefix(model, target_name)
    for match in _ARRAY.finditer(text):
        name, length, body = match.group(2), int(match.group(3)), match.group(4)
        if not name.startswith(prefix + "_"):
            raise ParseError(f"array {name} does not carry the prefix {prefix}_ (model and target)")
        key = name[len(prefix) + 1:]
        line = text.count("\n", 0, match.start()) + 1
        if key in ("param",) + LOOKUP_WORDS:
            values = [] if body.strip() == "0" else _parse_params(body, target, name, line)   # { 0 }: empty
        else:
            values = []
            for k, tok in enumerate(x.strip() for x in body.split(",")):
                hit = _INT.match(tok)
                if not hit:
                    raise ParseError(f"{name} row {k} (line {line}): {tok!r} is not an integer")
                values.append(int(hit.group(1)))
        if len(values) != length and not (length == 1 and not values):
            raise ParseError(f"{name} (line {line}): {len(values)} values for a declared length of {length}")
        arrays[key] = values
    missing = [k for k in ("op", "ofs", "child", "arg", "param", "slot_node", "var_slot", "clamp", "health")
               + LOOKUP_WORDS if k not in arrays]
    if missing:
        raise ParseError(f"missing table(s): {', '.join(prefix + '_' + k for k in missing)}")
    floor = _SCALAR.search(text)
    if not floor:
        raise ParseError(f"missing {prefix}_floor_raw")
    mode = _DERIVATIVES.search(text)
    if not mode or any(k not in arrays for k in DERIVED_ARRAYS):
        raise ParseError(f"missing a schedule ({', '.join(prefix + '_' + k for k in DERIVED_ARRAYS)} and the "
                         "derivatives= line)")
    n = len(arrays["op"])
    t = Tables(model, target, tuple(arrays["op"]), tuple(arrays["ofs"]), tuple(arrays["child"]),
               tuple(arrays["arg"]), tuple(arrays["param"]), tuple(arrays["slot_node"]),
               tuple(arrays["var_slot"]), tuple(arrays["clamp"]), tuple(arrays["health"]), n - 1,
               int(floor.group(2)), tuple(var_names), tuple(tuple(s) for s in var_states), mode.group(1))
    if not t.problems():                        # the schedule is derived data: it must be the tables' own
        for key in DERIVED_ARRAYS:
            want = getattr(t, key)
            got = arrays[key] if want else []         # an empty C array is written as { 0 }
            for k in range(max(len(want), len(got))):
                if k >= len(want) or k >= len(got) or want[k] != got[k]:
                    raise ParseError(f"{prefix}_{key} row {k}: {got[k] if k < len(got) else '(missing)'} is not the "
                                     f"schedule the tables give ({want[k] if k < len(want) else '(none)'})")
        object.__setattr__(t, "_file_words", {key: tuple(arrays[key]) for key in LOOKUP_WORDS})
        problems = lookup_word_problems(t)
        if check_words and problems:
            raise ParseError(f"{prefix}_{problems[0]}")
    return t


def lookup_word_problems(t: Tables) -> list[str]:
    """Where a parsed file's lookup words differ from the ones its tables give ("lk_val row 7: ..."; empty
    when they agree)."""
    out = []
    for key, got in getattr(t, "_file_words", {}).items():
        want = getattr(t, key)
        k = next((k for k in range(max(len(want), len(got)))
                  if k >= len(want) or k >= len(got) or not same_word(want[k], got[k])), None)
        if k is not None:
            out.append(f"{key} row {k}: {got[k] if k < len(got) else '(missing)'} is not the word the "
                       f"tables give ({want[k] if k < len(want) else '(none)'})")
    return out


def _parse_params(body: str, target, name: str, line: int) -> list:
    out = []
    for k, tok in enumerate(target.c.split_literals(body)):
        try:
            out.append(target.c.parse_literal(tok))
        except ValueError:
            raise ParseError(f"{name} row {k} (line {line}): {tok!r} is not a {target.name} literal") from None
    return out


_DEFINE = re.compile(r"#define\s+(\w+)_(N_NODES|N_EDGES|N_PARAMS|N_VARS|N_SLOTS|N_HEALTH|N_HEALTH_STATES|MAX_FANIN|ROOT|N_DOWN|N_UP_RUNS"
                     r"|N_DN_RUNS|N_CLAMPED|N_V|N_D|ROOT_V|ROOT_D)\s+(\d+)u")


def header_problems(t: Tables, header: str) -> list[str]:
    """Where ``<model>_tables.h`` disagrees with the tables (its sizes size the work buffer)."""
    want = {"N_NODES": t.n_nodes, "N_EDGES": len(t.child), "N_PARAMS": len(t.param), "N_VARS": t.n_vars,
            "N_SLOTS": t.n_slots, "N_HEALTH": len(t.health), "N_HEALTH_STATES": t.n_health_states,
            "MAX_FANIN": t.max_fanin, "ROOT": t.root,
            "N_DOWN": len(t.down), "N_UP_RUNS": len(t.up_run_n), "N_DN_RUNS": len(t.dn_run_n),
            "N_CLAMPED": len(t.clamped), "N_V": t.n_v, "N_D": t.n_d,
            "ROOT_V": t.root_v, "ROOT_D": t.root_d}
    got = {k: int(v) for _, k, v in _DEFINE.findall(header)}
    return [f"{t.model.upper()}_{k} is {got.get(k, 'missing')}, the tables need {v}" for k, v in want.items()
            if got.get(k) != v]

