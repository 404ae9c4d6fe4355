"""The tables files ``<model>_tables.c/.h``: every const array the evaluator reads, in the target's
literals (docs/tables.md, "The C renderer"), and :func:`render_all`, the four C files of a set of tables.
Output is deterministic: the same tables give byte-identical files."""
from __future__ import annotations

from iswhm_dsl.ac.circuit import Op
from iswhm_dsl.codegen.eval_c import render_eval_c, render_eval_h
from iswhm_dsl.codegen.header import banner
from iswhm_dsl.codegen.names import CPP_CLOSE, CPP_OPEN, comment_safe, model_names, symbol_prefix
from iswhm_dsl.tables.layout import (
    CIRCUIT_ONLY,
    DOWN_ARRAYS,
    INIT_ARRAYS,
    LOOKUP_ARRAYS,
    LOOKUP_WORDS,
    UP_ARRAYS,
    Tables,
    ctype_for,
)


def _array(ctype: str, name: str, values: list[str], per_line: int = 12) -> str:
    rows = [", ".join(values[k:k + per_line]) for k in range(0, len(values), per_line)] or ["0"]
    body = ",\n".join("    " + r for r in rows)
    return f"const {ctype} {name}[{max(len(values), 1)}] = {{\n{body}\n}};\n"


CIRCUIT_ONLY_NOTE = """/* The canonical circuit: `iswhm verify --tables` rebuilds the circuit from these rows and re-derives
   every schedule below from them, refusing a file where one row differs. The evaluator reads only the
   schedules, so the canonical rows are compiled only on request (-DISWHM_CIRCUIT_TABLES, e.g. for an
   on-board self-check) and take no flash otherwise. */"""


def render_tables_c(t: Tables, meta: dict) -> str:
    m = symbol_prefix(t.model, t.target.name)      # the arrays' prefix; the file keeps the model's name
    ct = t.target.c
    out = [banner(f"{t.model}_tables.c", meta), f'#include "{t.model}_tables.h"\n', CIRCUIT_ONLY_NOTE, "#if defined(ISWHM_CIRCUIT_TABLES)"]
    for name in CIRCUIT_ONLY:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append("#endif /* ISWHM_CIRCUIT_TABLES */\n")
    out.append(_array(f"{m}_word_t", f"{m}_param", [ct.literal(x) for x in t.param], t.target.literal_width))
    for name in ("var_slot", "clamp", "health") + INIT_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append(f"/* downward schedule: derivatives={t.derivatives} ({len(t.down)} of "
               f"{sum(1 for o in t.op if o >= int(Op.ADD))} inner nodes, {len(t.dn_dc)} terms, d[{t.n_d}]) */\n")
    for name in DOWN_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append(f"/* upward schedule: {len(t.up_run_n)} runs of (op, fan-in) over the inner nodes by level, "
               f"v[{t.n_v}] */\n")
    for name in UP_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append(f"/* observe-time lookups: {len(t.lk_slot)} nodes whose value depends on one variable's evidence, "
               f"{len(t.lk_val)} words by (variable, observed state) and {len(t.lk_none)} unobserved */\n")
    for name in LOOKUP_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    for name in LOOKUP_WORDS:
        out.append(_array(f"{m}_word_t", f"{m}_{name}", [ct.literal(x) for x in getattr(t, name)],
                          t.target.literal_width))
    out.append(f"const uint32_t {m}_floor_raw = {int(t.floor_raw)}u;\n")
    return "\n".join(out)


def render_tables_h(t: Tables, meta: dict) -> str:
    m = symbol_prefix(t.model, t.target.name)
    M, MM = m.upper(), t.model.upper()
    lines = [banner(f"{t.model}_tables.h", meta), f"#ifndef {M}_TABLES_H", f"#define {M}_TABLES_H", "",
             '#include "iswhm_eval.h"', "",
             f"#define {M}_N_NODES {t.n_nodes}u", f"#define {M}_N_EDGES {len(t.child)}u",
             f"#define {M}_N_PARAMS {len(t.param)}u", f"#define {M}_N_VARS {t.n_vars}u",
             f"#define {M}_N_SLOTS {t.n_slots}u", f"#define {M}_N_HEALTH {len(t.health)}u",
             f"#define {M}_N_HEALTH_STATES {t.n_health_states}u",
             f"#define {M}_MAX_FANIN {t.max_fanin}u", f"#define {M}_ROOT {t.root}u",
             f"#define {M}_N_DOWN {len(t.down)}u", f"#define {M}_N_UP_RUNS {len(t.up_run_n)}u",
             f"#define {M}_N_DN_RUNS {len(t.dn_run_n)}u", f"#define {M}_N_CLAMPED {len(t.clamped)}u",
             f"#define {M}_N_V {t.n_v}u", f"#define {M}_N_D {t.n_d}u",
             f"#define {M}_ROOT_V {t.root_v}u", f"#define {M}_ROOT_D {t.root_d}u", ""]
    lines += _names_block(t)
    lines += ["", CPP_OPEN, "#if defined(ISWHM_CIRCUIT_TABLES)   /* the canonical circuit (see the tables file) */"]
    for name in CIRCUIT_ONLY:
        vals = getattr(t, name)
        lines.append(f"extern const {ctype_for(vals)} {m}_{name}[{max(len(vals), 1)}];")
    lines.append("#endif")
    lines.append(f"extern const {m}_word_t {m}_param[{max(len(t.param), 1)}];")
    for name in ("var_slot", "clamp", "health") + INIT_ARRAYS + DOWN_ARRAYS + UP_ARRAYS + LOOKUP_ARRAYS:
        vals = getattr(t, name)
        lines.append(f"extern const {ctype_for(vals)} {m}_{name}[{max(len(vals), 1)}];")
    for name in LOOKUP_WORDS:
        lines.append(f"extern const {m}_word_t {m}_{name}[{max(len(getattr(t, name)), 1)}];")
    lines += [f"extern const uint32_t {m}_floor_raw;", "", CPP_CLOSE, f"#endif /* {M}_TABLES_H */", ""]
    return "\n".join(lines)


def _names_block(t: Tables) -> list[str]:
    """The model's named constants (docs/tables.md, "Names"): the same for every target of the model, so
    guarded by <MODEL>_NAMES_H (two targets' headers can share a translation unit)."""
    MM = t.model.upper()
    lines = [f"/* names of model {t.model}: variables (index), their states (index within the variable),",
             f"   health outputs ({MM}_OUT_*: k as iswhm_health_var takes it) and health posteriors ({MM}_POST_*:",
             f"   the position in iswhm_health_posteriors' array); C identifiers, collisions numbered _2, _3, ... */",
             f"#ifndef {MM}_NAMES_H", f"#define {MM}_NAMES_H",
             f"#define {MM}_N_VARS {t.n_vars}u", f"#define {MM}_N_HEALTH {len(t.health)}u",
             f"#define {MM}_N_HEALTH_STATES {t.n_health_states}u"]
    for macro, value, what in model_names(t.model, t.var_names, t.var_states, t.health):
        lines.append(f"#define {macro} {value}u   /* {comment_safe(what)} */")
    lines.append(f"#endif /* {MM}_NAMES_H */")
    return lines


def render_all(t: Tables, meta: dict) -> dict[str, str]:
    """The four C files, by file name."""
    m = t.model
    return {f"{m}_tables.c": render_tables_c(t, meta), f"{m}_tables.h": render_tables_h(t, meta),
            "iswhm_eval.c": render_eval_c(t, meta), "iswhm_eval.h": render_eval_h(t, meta)}
