"""The on-board footprint of a build, counted from the C types (docs/tables.md, "Footprint"): the evaluator's
tables and work buffer (:meth:`Tables.sizes`), the evidence preprocessing (its const tables in flash; its ring
buffers, heads, counts and hysteresis intervals in RAM) and the telemetry (its fault-slot tables). Code is
not counted here: `iswhm tables --report` measures the ARM build of every generated C file.

:func:`budget_problems` checks the figures against a RAM / flash budget (``--max-ram`` / ``--max-flash``);
:data:`NXT` is the rover's whole memory (AT91SAM7S256), against which the report warns when no budget is
given and the footprint takes more than :data:`NXT_SHARE` of it (OSEK, the firmware and the other tasks
share the rest)."""
from __future__ import annotations

from fractions import Fraction

NXT = {"flash": 256 * 1024, "ram": 64 * 1024}
NXT_SHARE = Fraction(1, 4)


def _bytes(ctype: str) -> int:
    return {"uint8_t": 1, "int8_t": 1, "uint16_t": 2, "int16_t": 2, "uint32_t": 4, "int32_t": 4}[ctype]


def preprocess_sizes(plan) -> tuple[dict[str, int], dict[str, int]]:
    """(flash, RAM) of the generated preprocessing (codegen/preprocess_c.py's arrays, at least one entry each)."""
    nv = len(plan.vars)
    if nv == 0:
        return {}, {}
    n = max(nv, 1)
    thr = max(sum(len(v.thresholds) for v in plan.vars), 1)
    st = max(sum(len(v.states) for v in plan.vars), 1)
    pool = max(sum(v.size for v in plan.vars), 1)
    flash = {"pp_tables": n * (_bytes("uint16_t") + 1 + 1 + 2 + 2 + 4 + 4) + (nv + 1) * 2 * 2 + thr * 4 + st * 2}
    ram = {"pp_windows": pool * _bytes("int32_t"), "pp_state": n * (2 + 2 + 2)}
    return flash, ram


def telemetry_sizes(layout) -> dict[str, int]:
    """Flash of the telemetry's fault-slot tables (iswhm_fault_var / iswhm_fault_state)."""
    from iswhm_dsl.tables.layout import ctype_for

    n = max(len(layout.faults), 1)
    return {"telemetry_tables": n * (_bytes(ctype_for([v for v, _ in layout.faults] or [0]))
                                     + _bytes(ctype_for([s for _, s in layout.faults] or [0])))}


def footprint(tables, plan, layout) -> dict:
    """Flash and RAM by part and in total: the evaluator's (Tables.sizes), preprocessing's and telemetry's."""
    s = tables.sizes()
    pf, pr = preprocess_sizes(plan) if plan is not None else ({}, {})
    flash = {**s["flash"], **pf, **(telemetry_sizes(layout) if layout is not None else {})}
    ram = {**s["ram"], **pr}
    return {"flash": flash, "flash_total": sum(flash.values()), "ram": ram, "ram_total": sum(ram.values())}


def budget_problems(fp: dict, max_flash: int | None, max_ram: int | None) -> list[str]:
    """One message per budget exceeded, naming the budget and the figure (empty when within)."""
    out = []
    if max_flash is not None and fp["flash_total"] > max_flash:
        out.append(f"flash {fp['flash_total']} B exceeds --max-flash {max_flash} B (tables, preprocessing and "
                   "telemetry constants; code comes on top, see --report)")
    if max_ram is not None and fp["ram_total"] > max_ram:
        out.append(f"RAM {fp['ram_total']} B exceeds --max-ram {max_ram} B (work buffer and preprocessing windows)")
    return out


def budget_warnings(fp: dict, measured: dict | None, max_flash: int | None, max_ram: int | None) -> list[str]:
    """The report's warnings: a figure (counted, or the ARM build's when ``measured`` = {"flash", "ram"}) above
    the given budget, or, with none given, above NXT_SHARE of the NXT's memory."""
    out = []
    for what, total, limit in (("flash", fp["flash_total"], max_flash), ("RAM", fp["ram_total"], max_ram)):
        key = what.lower()
        figure = max(total, (measured or {}).get(key, 0))
        if limit is not None:
            if figure > limit:
                out.append(f"warning: {what} {figure} B exceeds the budget --max-{key} {limit} B")
        elif figure > NXT[key] * NXT_SHARE:
            out.append(f"warning: {what} {figure} B is {100 * figure / NXT[key]:.0f}% of the NXT's {NXT[key]} B "
                       f"(more than {float(NXT_SHARE):.0%}; set a budget with --max-{key})")
    return out


def budget_line(fp: dict, measured: dict | None) -> str:
    """The report's line of the footprint against the NXT's memory (always printed)."""
    parts = []
    for what in ("flash", "ram"):
        figure = max(fp[f"{what}_total"], (measured or {}).get(what, 0))
        parts.append(f"{what if what == 'flash' else 'RAM'} {figure} B = {100 * figure / NXT[what]:.1f}% of the NXT's "
                     f"{NXT[what]} B")
    return "on-board footprint: " + ", ".join(parts) + " (counted, or the ARM build's when larger)"
