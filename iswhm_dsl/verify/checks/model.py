"""Model check (ISW1xx): every invariant ``Model.check()`` enforces, with CPT rows re-checked exactly.

The shape, range and normalisation of every CPT row are recomputed here in exact rationals, row by
row, each finding pointing at the row's span; the remaining invariants (names, parents, cycles,
clamps) are taken from :meth:`Model.problems` and mapped onto stable ``ISW1xx`` codes.
"""
from __future__ import annotations

from fractions import Fraction

from iswhm_dsl.model import Model, Variable
from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check
from iswhm_dsl.verify.context import VerifyContext

# Model.problems() code -> verifier code (rows E204-E206 are re-done below, not mapped).
MAPPED = {"E200": "ISW101", "E201": "ISW102", "E202": "ISW103", "E203": "ISW104", "E207": "ISW108",
          "E208": "ISW109", "E209": "ISW110", "E210": "ISW111", "W211": "ISW112"}
REDONE = {"E204", "E205", "E206"}
# When the loader refuses the model, its own row diagnostics are mapped too.
LOADER = dict(MAPPED, E204="ISW105", E205="ISW106", E206="ISW107")


class ModelCheck(Check):
    name = "model"
    title = "Model invariants and exact CPT normalisation"
    needs_valid_model = False
    rules = (
        Rule("ISW101", "error", "duplicate variable name", "Every variable name is declared once."),
        Rule("ISW102", "error", "duplicate state name", "The states of a variable are distinct."),
        Rule("ISW103", "error", "unknown parent", "Every parent names a variable of the model."),
        Rule("ISW104", "error", "cycle in the parent graph", "A Bayesian network is a DAG."),
        Rule("ISW105", "error", "CPT shape", "One row per parent configuration, one entry per state."),
        Rule("ISW106", "error", "CPT entry outside [0, 1]", "Every entry is a probability."),
        Rule("ISW107", "error", "CPT row does not sum to exactly 1",
             "Each row sums to 1 in exact rational arithmetic (declare `tolerance:` to renormalise rounding)."),
        Rule("ISW108", "error", "variable without states", "A variable needs at least one state."),
        Rule("ISW109", "error", "self or repeated parent", "A variable is not its own parent; parents are distinct."),
        Rule("ISW110", "error", "clamp state unknown", "`clamp:` names a state of the variable."),
        Rule("ISW111", "error", "invalid name", "Names are non-empty and contain no white space."),
        Rule("ISW112", "warning", "row renormalised within tolerance",
             "The loader renormalised a row whose sum was off by at most the declared tolerance."),
        Rule("ISW113", "error", "other model invariant", "An invariant of Model.check() with no dedicated code."),
    )

    def run(self, ctx: VerifyContext) -> list[Finding]:
        model = ctx.model
        out: list[Finding] = []
        if model is None:                     # the loader refused it: report its diagnostics
            for d in ctx.load_diagnostics:
                code = LOADER.get(d.code, "ISW113")
                var = _loader_variable(d.message)
                out.append(self.finding(code, f"{d.message} [{d.code}]", Location(span=d.span, variable=var), d.hint,
                                        "warning" if d.severity == "warning" else "error"))
            return out
        for d in list(model.warnings) + model.problems():
            if d.code in REDONE:
                continue
            code = MAPPED.get(d.code, "ISW113")
            severity = "warning" if d.severity == "warning" else "error"
            out.append(self.finding(code, f"{d.message} [{d.code}]", Location(span=d.span,
                                    variable=_variable_named(model, d)), d.hint, severity))
        for var in model.variables:
            out.extend(self._rows(model, var))
        return out

    def _rows(self, model: Model, var: Variable) -> list[Finding]:
        """Shape, range and exact normalisation of every row of one CPT."""
        known = {v.name: v for v in model.variables}
        if not var.states or any(p not in known for p in var.parents):
            return []
        need = 1
        for p in var.parents:
            need *= max(known[p].card, 1)
        if len(var.cpt) != need:
            return [self.finding("ISW105", f"CPT of {var.name!r} has {len(var.cpt)} rows; its parents need {need}",
                                 Location(span=var.span, variable=var.name),
                                 "one row per combination of parent states")]
        out = []
        for r, row in enumerate(var.cpt):
            loc = Location(span=var.row_span(r), variable=var.name, row=r)
            label = _row_label(model, var, r)
            if len(row) != var.card:
                out.append(self.finding("ISW105", f"CPT row {r} ({label}) of {var.name!r} has {len(row)} entries; "
                                        f"{var.name!r} has {var.card} states", loc))
                continue
            exact = [Fraction(x) for x in row]
            bad = [x for x in exact if not (0 <= x <= 1)]
            if bad:
                out.append(self.finding("ISW106", f"CPT row {r} ({label}) of {var.name!r} has entry {bad[0]} "
                                        "outside [0, 1]", loc))
                continue
            total = sum(exact, Fraction(0))
            if total != 1:
                out.append(self.finding("ISW107", f"CPT row {r} ({label}) of {var.name!r} sums to {total} "
                                        f"(~{float(total):.12g}), not exactly 1", loc,
                                        f"off by {float(total - 1):+.3g}; fix the entries or declare a tolerance"))
        return out


def _row_label(model: Model, var: Variable, r: int) -> str:
    """Parent assignment of row ``r`` as text, e.g. ``FS=ok, Cmd=on`` (``prior`` for roots)."""
    if not var.parents:
        return "prior"
    states = [model[p].states for p in var.parents]
    idx = []
    for s in reversed(states):
        idx.append(r % len(s))
        r //= len(s)
    idx.reverse()
    return ", ".join(f"{p}={st[i]}" for p, st, i in zip(var.parents, states, idx))


def _variable_named(model: Model, d) -> str | None:
    """The variable a Model diagnostic is about (first quoted name that is a variable)."""
    parts = d.message.split("'")
    for i in range(1, len(parts), 2):
        if parts[i] in model:
            return parts[i]
    return None


def _loader_variable(message: str) -> str | None:
    """The variable a loader diagnostic is about: the name after " of '" (row, clamp and parent
    messages), else the first quoted name; None when nothing is quoted (cycles list their path)."""
    if " of '" in message:
        return message.split(" of '", 1)[1].split("'", 1)[0]
    quoted = message.split("'")
    return quoted[1] if len(quoted) > 2 else None
