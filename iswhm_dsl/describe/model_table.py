"""The text table ``iswhm show`` prints: variables grouped by kind, then the module instances."""
from __future__ import annotations

from iswhm_dsl.model import Kind, Model, Variable
from iswhm_dsl.numbers import format_fraction

# Figure 6 reads top to bottom: commands, then what they drive, then what is observed.
KIND_ORDER = (Kind.CMD, Kind.HEALTH, Kind.STATUS, Kind.SENSOR, Kind.BEHAVIOR, None)
HEADER = ("name", "states", "parents", "CPT", "instance")


def kind_title(kind: Kind | None) -> str:
    return kind.value if kind is not None else "(no kind)"


def cpt_size(var: Variable) -> str:
    """``rows x states``; a 0/1 table is marked ``det``, a clamped node shows its clamp state."""
    text = f"{len(var.cpt)}x{var.card}"
    if var.deterministic:
        text += " det"
    if var.clamp is not None:
        text += f" clamp={var.clamp}"
    return text


def row_of(var: Variable) -> tuple[str, ...]:
    return (var.name, ", ".join(var.states), ", ".join(var.parents) or "-", cpt_size(var),
            var.instance or "-")


def format_rows(rows: list[tuple[str, ...]], indent: str = "  ") -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    out = []
    for r in rows:
        cells = [cell.ljust(w) for cell, w in zip(r, widths)]
        out.append((indent + "  ".join(cells)).rstrip())
    return out


def rule_line(var: Variable) -> str | None:
    """``name: if A then B (weight w)`` for a flight-rule node that kept its source text."""
    rule = var.attrs.get("rule") if isinstance(var.attrs, dict) else None
    if not isinstance(rule, dict) or "if" not in rule or "then" not in rule:
        return None
    weight = rule.get("weight", 1)
    text = format_fraction(weight) if not isinstance(weight, str) else weight
    return f"  {var.name}: if {rule['if']} then {rule['then']} (weight {text})"


def variable_table(model: Model) -> str:
    """The whole ``show`` report as text (ends with a newline; same model => same text)."""
    lines = [f"model {model.name}: {len(model)} variables, {len(model.instances)} module instances"]
    if model.source:
        lines[0] += f" ({model.source})"
    for kind in KIND_ORDER:
        group = [v for v in model.variables if v.kind is kind]
        if not group:
            continue
        lines.append("")
        lines.append(f"{kind_title(kind)} ({len(group)})")
        lines.extend(format_rows([HEADER] + [row_of(v) for v in group]))
    rules = [line for line in map(rule_line, model.variables) if line is not None]
    if rules:
        lines.append("")
        lines.append(f"flight rules ({len(rules)})")
        lines.extend(rules)
    instances = model.instances
    lines.append("")
    lines.append(f"module instances ({len(instances)})")
    if not instances:
        lines.append("  (none)")
    for path, names in instances.items():
        lines.append(f"  {path}: " + ", ".join(names))
    return "\n".join(lines) + "\n"
