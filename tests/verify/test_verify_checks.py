"""Unit tests of the checks on hand-built models: exact row normalisation, node-kind rules,
diagnosability against brute-force enumeration, and the pipeline's extension point."""
from __future__ import annotations

import dataclasses
import itertools
import random
from fractions import Fraction as F

from iswhm_dsl.errors import Span
from iswhm_dsl.model import Kind, Model, Variable
from iswhm_dsl.verify.checks.diagnosability import DiagnosabilityCheck
from iswhm_dsl.verify.checks.kinds import KindsCheck
from iswhm_dsl.verify.checks.model import ModelCheck
from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check
from iswhm_dsl.verify.context import VerifyContext, VerifyOptions
from iswhm_dsl.verify.pipeline import CHECKS, Pipeline, default_pipeline

from oracles.verify_support import figure1_model, naive_circuit


def codes(findings):
    return [f.code for f in findings]


def test_rows_rechecked_exactly_row_by_row():
    m = figure1_model()
    se = m["SE"]
    spans = tuple(Span("x.yaml", 10 + r, 5) for r in range(3))
    bad = dataclasses.replace(se, cpt=(se.cpt[0], (F(3, 10), F(7, 10) + F(1, 10 ** 12)), (F(11, 10), F(-1, 10))),
                              row_spans=spans)
    model = m.replace_variables([m["FS"], bad, m["SF"]])
    out = ModelCheck().run(VerifyContext(model))
    assert codes(out) == ["ISW107", "ISW106"]
    assert out[0].location.row == 1 and out[0].location.span.line == 11 and out[0].location.variable == "SE"
    assert "FS=f" in out[0].message and "1000000000001/1000000000000" in out[0].message
    assert out[1].location.row == 2


def test_model_invariants_mapped():
    m = figure1_model()
    dup = dataclasses.replace(m["SE"], name="SF")
    model = m.replace_variables([m["FS"], dup, m["SF"]])
    assert "ISW101" in codes(ModelCheck().run(VerifyContext(model)))
    orphan = dataclasses.replace(m["SE"], parents=("Nope",))
    assert "ISW103" in codes(ModelCheck().run(VerifyContext(m.replace_variables([m["FS"], orphan, m["SF"]]))))


def pump(**changes) -> Model:
    """H -> S <- U <- C, plus a flight-rule node; keyword args replace variables by name."""
    c = Variable("C", ("off", "on"), (), ((F(1, 2), F(1, 2)),), Kind.CMD)
    h = Variable("H", ("ok", "bad"), (), ((F(9, 10), F(1, 10)),), Kind.HEALTH)
    u = Variable("U", ("lo", "hi"), ("C",), ((F(9, 10), F(1, 10)), (F(1, 10), F(9, 10))), Kind.STATUS)
    s = Variable("S", ("lo", "hi"), ("U", "H"), ((F(9, 10), F(1, 10)), (F(1, 2), F(1, 2)),
                                                  (F(1, 10), F(9, 10)), (F(1, 2), F(1, 2))), Kind.SENSOR)
    r = Variable("rule.r", ("holds", "violated"), ("S",), ((F(1), F(0)), (F(1, 10), F(9, 10))), Kind.BEHAVIOR,
                 clamp="holds", attrs={"rule": {"if": "S == hi", "then": "true", "weight": "0.9"}})
    vs = {v.name: v for v in (c, h, u, s, r)}
    vs.update(changes)
    return Model(tuple(v for v in vs.values() if v is not None))


def test_kinds_clean_and_flight_rule_rules():
    assert KindsCheck().run(VerifyContext(pump())) == []
    m = pump()
    unclamped = dataclasses.replace(m["rule.r"], clamp=None)
    # not clamped: also barren (nothing observable below it)
    assert codes(KindsCheck().run(VerifyContext(pump(**{"rule.r": unclamped})))) == ["ISW206", "ISW208"]
    hard = dataclasses.replace(m["rule.r"], attrs={"rule": {"weight": "1"}})
    assert codes(KindsCheck().run(VerifyContext(pump(**{"rule.r": hard})))) == ["ISW206"]


def test_sensor_dependence_is_along_paths():
    """S2 <- U <- H: a HEALTH ancestor two steps up counts (documented choice: ancestors, not parents)."""
    m = pump()
    h2 = Variable("H2", ("ok", "bad"), (), ((F(9, 10), F(1, 10)),), Kind.HEALTH)
    u2 = Variable("U2", ("a", "b"), ("H2",), ((F(1, 2), F(1, 2)), (F(1, 5), F(4, 5))), Kind.STATUS)
    s2 = Variable("S2", ("a", "b"), ("U2",), ((F(1, 2), F(1, 2)), (F(1, 5), F(4, 5))), Kind.SENSOR)
    model = Model(m.variables + (h2, u2, s2))
    assert KindsCheck().run(VerifyContext(model)) == []


def test_no_kinds_is_one_note():
    m = figure1_model()
    plain = m.replace_variables([dataclasses.replace(v, kind=None) for v in m.variables])
    assert codes(KindsCheck().run(VerifyContext(plain))) == ["ISW209"]


# ---- diagnosability against brute force ------------------------------------------------------------
def brute_groups(model: Model) -> list[list[str]]:
    """Ambiguity groups by enumerating the joint in exact rationals (independent of the circuit)."""
    vs = model.variables
    idx = {v.name: i for i, v in enumerate(vs)}
    health = [i for i, v in enumerate(vs) if v.kind is Kind.HEALTH]
    obs = [i for i, v in enumerate(vs) if v.kind in (Kind.SENSOR, Kind.CMD) and v.clamp is None]
    clamps = {i: v.state_index(v.clamp) for i, v in enumerate(vs) if v.clamp}
    hyps = [("nominal", {h: 0 for h in health})]
    for h in health:
        for s in range(1, vs[h].card):
            hyps.append((f"{vs[h].name}={vs[h].states[s]}", {**{g: 0 for g in health}, h: s}))
    dists = {}
    for name, e in hyps:
        e = {**e, **clamps}
        dist: dict = {}
        total = F(0)
        for x in itertools.product(*(range(v.card) for v in vs)):
            if any(x[i] != s for i, s in e.items()):
                continue
            p = F(1)
            for i, v in enumerate(vs):
                row = 0
                for q in v.parents:
                    row = row * vs[idx[q]].card + x[idx[q]]
                p *= v.cpt[row][x[i]]
            key = tuple(x[i] for i in obs)
            dist[key] = dist.get(key, F(0)) + p
            total += p
        if total:
            dists[name] = tuple(sorted((k, v / total) for k, v in dist.items() if v))
    groups: dict = {}
    for name, _ in hyps:
        if name in dists:
            groups.setdefault(dists[name], []).append(name)
    return sorted(g for g in groups.values() if len(g) > 1)


def brute_detected_by(model: Model) -> dict:
    """Per fault: sensors whose marginal differs from nominal, with the largest state-probability change."""
    vs = model.variables
    idx = {v.name: i for i, v in enumerate(vs)}
    health = [i for i, v in enumerate(vs) if v.kind is Kind.HEALTH]
    sensors = [i for i, v in enumerate(vs) if v.kind is Kind.SENSOR]

    def marginals(e):
        m = {i: [F(0)] * vs[i].card for i in sensors}
        total = F(0)
        for x in itertools.product(*(range(v.card) for v in vs)):
            if any(x[i] != s for i, s in e.items()):
                continue
            p = F(1)
            for i, v in enumerate(vs):
                row = 0
                for q in v.parents:
                    row = row * vs[idx[q]].card + x[idx[q]]
                p *= v.cpt[row][x[i]]
            total += p
            for i in sensors:
                m[i][x[i]] += p
        return {i: [a / total for a in m[i]] for i in sensors}

    nominal = marginals({h: 0 for h in health})
    out = {}
    for h in health:
        for s in range(1, vs[h].card):
            mh = marginals({**{g: 0 for g in health}, h: s})
            found = [(vs[i].name, max(abs(a - b) for a, b in zip(mh[i], nominal[i]))) for i in sensors
                     if mh[i] != nominal[i]]
            out[f"{vs[h].name}={vs[h].states[s]}"] = sorted(found, key=lambda t: (-t[1], t[0]))
    return out


def random_health_model(rng: random.Random) -> Model:
    def row(card, coarse):
        w = [rng.choice([1, 2]) if coarse else rng.randint(1, 9) for _ in range(card)]
        return tuple(F(x, sum(w)) for x in w)
    hs = [Variable(f"H{i}", ("ok", "bad"), (), (row(2, False),), Kind.HEALTH) for i in range(3)]
    u = Variable("U", ("a", "b"), ("H0",), (row(2, False), row(2, False)), Kind.STATUS)
    sensors = []
    for j in range(2):
        parents = tuple(sorted(rng.sample(["U", "H1", "H2"], 2)))
        # coarse rows make coincidences (ambiguity groups) likely
        sensors.append(Variable(f"S{j}", ("a", "b"), parents, tuple(row(2, True) for _ in range(4)), Kind.SENSOR))
    return Model(tuple(hs + [u] + sensors))


def diag_facts(model, **opts):
    ctx = VerifyContext(model, VerifyOptions(**opts), circuit=naive_circuit(model))
    ctx.facts["equivalence"] = {"equivalent": True}   # the circuit is the literal network polynomial
    DiagnosabilityCheck().run(ctx)
    return ctx.facts["diagnosability"]


def groups_of(model, **opts):
    return sorted(diag_facts(model, **opts)["ambiguity_groups"])


def test_diagnosability_matches_brute_force():
    rng = random.Random(5)
    seen_groups = 0
    for _ in range(25):
        m = random_health_model(rng)
        want = brute_groups(m)
        assert groups_of(m) == want
        seen_groups += bool(want)
        # single and pairwise marginals: with 2 observables the pair marginal is the full joint
        assert groups_of(m, max_observable_joint=1) == want
        got = diag_facts(m)["detected_by"]
        for fault, sensors in brute_detected_by(m).items():
            assert [name for name, _ in got[fault]] == [name for name, _ in sensors]
            for (_, g), (_, w) in zip(got[fault], sensors):
                assert abs(g - float(w)) <= 1e-6 * max(1.0, float(w))
    assert seen_groups >= 3


def test_diagnosability_skips_without_equivalence():
    m = random_health_model(random.Random(1))
    ctx = VerifyContext(m, circuit=naive_circuit(m))
    report = Pipeline([DiagnosabilityCheck()]).run(ctx)
    assert report.results[0].status == "skipped"


# ---- extension point ---------------------------------------------------------------------------------
class FakePlugin(Check):
    name = "fake"
    title = "fake plug-in"
    rules = (Rule("ISW699", "error", "fake rule", "test rule"),)
    needs_circuit = True

    def enabled(self, options):
        return "fake_bits" in options.extra

    def run(self, ctx):
        return [self.finding("ISW699", f"bits={ctx.options.extra['fake_bits']}", Location(node=ctx.circuit().root))]


def test_a_plug_in_check_registers_and_runs():
    m = figure1_model()
    pipe = default_pipeline()
    pipe.add(FakePlugin(), after="equivalence")
    assert pipe.names() == ["model", "kinds", "structure", "equivalence", "fake", "diagnosability", "bounds"]
    off = pipe.run(VerifyContext(m, circuit=naive_circuit(m)))
    assert "fake" not in [r.name for r in off.results] and off.passed
    on = pipe.run(VerifyContext(m, VerifyOptions(extra={"fake_bits": 15}), circuit=naive_circuit(m)))
    res = next(r for r in on.results if r.name == "fake")
    assert res.status == "failed" and res.findings[0].message == "bits=15" and on.exit_status == 1
    assert isinstance(res.findings[0], Finding)


def test_the_bounds_check_stays_off_unless_asked_for():
    """The pipeline lists the bounds check (ISW6xx), which does not run without its options."""
    m = figure1_model()
    report = default_pipeline().run(VerifyContext(m, circuit=naive_circuit(m)))
    assert [r.name for r in report.results] == ["model", "kinds", "structure", "equivalence", "diagnosability"]
    assert [c.name for c in CHECKS] == ["model", "kinds", "structure", "equivalence", "diagnosability", "bounds"]


def test_marginal_method_only_coarsens_the_exact_partition():
    """With 3 sensors the pairwise-marginal groups may merge exact groups but never split them, and
    every fault the exact method separates from nominal by a single sensor stays separated."""
    rng = random.Random(9)
    for _ in range(15):
        m = random_health_model(rng)
        extra = Variable("S9", ("a", "b"), ("H2",), ((F(1, 2), F(1, 2)), (F(1, 2), F(1, 2))), Kind.SENSOR)
        m = Model(m.variables + (extra,))
        exact = diag_facts(m)
        approx = diag_facts(m, max_observable_joint=1)
        assert exact["exhaustive"] and not approx["exhaustive"]
        for group in exact["ambiguity_groups"]:
            assert any(set(group) <= set(g) for g in approx["ambiguity_groups"]), (group, approx)
        assert exact["detected_by"] == approx["detected_by"]
        assert sorted(exact["ambiguity_groups"]) == brute_groups(m)
