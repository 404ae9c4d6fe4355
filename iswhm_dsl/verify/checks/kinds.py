"""Node-kind rules (ISW2xx) from the paper's section 3: which edges the five node kinds may have.

Rules apply to variables that declare a kind; a model with no kinds at all (an imported network)
gets one note and no kind findings. "Observable" means SENSOR or CMD, or clamped (flight-rule
BEHAVIOR nodes are always observed in their clamp state). ``depends on`` and ``can influence`` are
taken along directed paths (ancestors / descendants), so ``H -> U -> S`` counts for both.
"""
from __future__ import annotations

from iswhm_dsl.model import Kind, Model, Variable
from iswhm_dsl.verify.checks.graph import children_map, parents_map, reach
from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check
from iswhm_dsl.verify.context import VerifyContext


def observable(v: Variable) -> bool:
    return v.kind in (Kind.SENSOR, Kind.CMD) or v.clamp is not None


class KindsCheck(Check):
    name = "kinds"
    title = "Node-kind rules of the paper's section 3"
    rules = (
        Rule("ISW201", "error", "CMD node with a parent",
             "CMD nodes are root nodes: commands are ground truth, clamped by the command signals."),
        Rule("ISW202", "error", "HEALTH node with a SENSOR parent",
             "Health causes readings, never the other way round: a SENSOR is never a parent of a HEALTH node."),
        Rule("ISW203", "error", "SENSOR that depends on no HEALTH or STATUS node",
             "Every SENSOR has a HEALTH or STATUS ancestor (patterns {H,U}->S, {H}->S, {U}->S); "
             "otherwise its reading says nothing about the system."),
        Rule("ISW204", "error", "HEALTH node that influences no SENSOR (undiagnosable)",
             "Every HEALTH node has a SENSOR descendant; otherwise no evidence can ever change its posterior."),
        Rule("ISW205", "error", "declared-deterministic CPT with a row that is not 0/1",
             "A node declared deterministic (function:, weight-1 flight rule) has only 0 and 1 in its CPT."),
        Rule("ISW206", "warning", "flight-rule node not set up as a clamped BEHAVIOR node",
             "A flight-rule node is kind BEHAVIOR, clamped (normally to `holds`), and deterministic iff its "
             "weight is 1."),
        Rule("ISW207", "warning", "disconnected variable",
             "A variable with neither parents nor children plays no part in any diagnosis."),
        Rule("ISW208", "warning", "unused variable (no observable descendant)",
             "A non-observable variable with no SENSOR, CMD or clamped descendant is barren: it changes "
             "no posterior and only costs circuit size."),
        Rule("ISW209", "note", "model declares no node kinds",
             "Node-kind rules and diagnosability need kinds; imported networks usually have none."),
    )

    def run(self, ctx: VerifyContext) -> list[Finding]:
        model = ctx.model
        if all(v.kind is None for v in model.variables):
            return [self.finding("ISW209", f"model {model.name!r} declares no node kinds; node-kind rules skipped",
                                 Location(span=model.variables[0].span if model.variables else None))]
        kids = children_map(model)
        pars = parents_map(model)
        out: list[Finding] = []
        for v in model.variables:
            loc = Location(span=v.span, variable=v.name)
            if v.kind is Kind.CMD and v.parents:
                out.append(self.finding("ISW201", f"CMD node {v.name!r} has parents {list(v.parents)}", loc,
                                        "make it a root, or model an unreliable command as a STATUS node "
                                        "with a HEALTH parent"))
            if v.kind is Kind.HEALTH:
                bad = [p for p in v.parents if model[p].kind is Kind.SENSOR]
                if bad:
                    out.append(self.finding("ISW202", f"HEALTH node {v.name!r} has SENSOR parent {bad[0]!r}", loc,
                                            f"reverse the edge: {v.name} -> {bad[0]}"))
                if not any(model[d].kind is Kind.SENSOR for d in reach(v.name, kids)):
                    out.append(self.finding("ISW204", f"HEALTH node {v.name!r} has no SENSOR descendant: "
                                            "it is undiagnosable", loc,
                                            "connect it to a sensor (directly or through a STATUS node)"))
            if v.kind is Kind.SENSOR:
                anc = reach(v.name, pars)
                if not any(model[a].kind in (Kind.HEALTH, Kind.STATUS) for a in anc):
                    out.append(self.finding("ISW203", f"SENSOR {v.name!r} depends on no HEALTH or STATUS node", loc,
                                            "give it the status it measures and/or its health as parents"))
            out.extend(self._deterministic(model, v))
            out.extend(self._flight_rule(v, loc))
            if not v.parents and not kids[v.name]:
                out.append(self.finding("ISW207", f"variable {v.name!r} is disconnected (no parents, no children)",
                                        loc, "connect it or remove it"))
            elif v.kind is not Kind.HEALTH and not observable(v):
                if not any(observable(model[d]) for d in reach(v.name, kids)):
                    out.append(self.finding("ISW208", f"{_kind(v)} {v.name!r} has no observable descendant; "
                                            "it changes no posterior", loc,
                                            "observe one of its effects, or remove it"))
        return out

    def _deterministic(self, model: Model, v: Variable) -> list[Finding]:
        if not v.deterministic:
            return []
        for r, row in enumerate(v.cpt):
            if any(x not in (0, 1) for x in row):
                return [self.finding("ISW205", f"{v.name!r} is declared deterministic but CPT row {r} is "
                                     f"[{', '.join(str(x) for x in row)}]",
                                     Location(span=v.row_span(r), variable=v.name, row=r),
                                     "use a 0/1 row, or drop `deterministic` (give the rule a weight < 1)")]
        return []

    def _flight_rule(self, v: Variable, loc: Location) -> list[Finding]:
        rule = v.attrs.get("rule") if isinstance(v.attrs, dict) or hasattr(v.attrs, "get") else None
        if not rule:
            return []
        problems = []
        if v.kind is not Kind.BEHAVIOR:
            problems.append(f"is kind {v.kind.value if v.kind else 'none'}, not BEHAVIOR")
        if v.clamp is None:
            problems.append("is not clamped")
        weight = rule.get("weight") if hasattr(rule, "get") else None
        if weight is not None:
            from fractions import Fraction

            try:
                hard = Fraction(str(weight)) == 1
            except (ValueError, ZeroDivisionError):
                hard = None
            if hard is not None and hard != v.deterministic:
                problems.append(f"has weight {weight} but deterministic={v.deterministic}")
        if not problems:
            return []
        return [self.finding("ISW206", f"flight-rule node {v.name!r} " + "; ".join(problems), loc)]


def _kind(v: Variable) -> str:
    return v.kind.value if v.kind else "variable"
