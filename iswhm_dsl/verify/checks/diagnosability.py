"""Diagnosability (ISW3xx): which single faults can some observation tell apart?

Hypotheses: *nominal* (every HEALTH node in its first state, taken as ok) and every *single fault*
(one HEALTH node in one of its other states, all other HEALTH nodes ok). Evidence always includes
the clamped flight-rule nodes in their clamp state. Observables are the SENSOR and CMD nodes. Two
hypotheses h, g are *separated* when the distributions P(O | h, clamps) and P(O | g, clamps) differ,
i.e. some assignment of the observables has a different probability under them.

Computation (only once the equivalence check has shown the circuit computes the spec's network
polynomial): P(o, h, clamps) is the circuit evaluated at the indicators of that evidence (f(lambda(e))
= P(e)), in exact rational arithmetic mapped into two prime fields GF(2^31-1) and GF(2^31-19) (so
equal rationals give equal images, and different ones collide only if both primes divide the
numerator of their difference). Distributions are normalised in the field and compared as
signatures; "same distribution" is an equivalence relation, so hypotheses with equal signatures form
the ambiguity groups directly (no union-find needed).

Coverage: when the observables have at most ``max_observable_joint`` joint assignments (and the
evaluations fit a work budget of evidence sets x circuit nodes) the full distribution is compared
(exact). Otherwise the marginal of every single observable is compared, and
for hypotheses that those leave together, the joint marginal of every pair of observables. Then a
group is "not separated by any one or two observations"; three or more observations together might
still separate it, which the report says. If even the pairs exceed the budget, the groups left are
"not separated by any single observation", and the report says that too.
"""
from __future__ import annotations

import itertools

import numpy as np

from iswhm_dsl.model import Kind
from iswhm_dsl.verify.analysis import field
from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check, SkipCheck
from iswhm_dsl.verify.context import VerifyContext

PRIMES = (field.P31, field.P31B)
CHUNK = 2048          # evidence sets per circuit evaluation (fewer for big circuits: field.batch_size)
WORK_BUDGET = 400_000_000   # evidence sets x circuit nodes one run may spend (a few seconds per prime)


class DiagnosabilityCheck(Check):
    name = "diagnosability"
    title = "Single-fault diagnosability and ambiguity groups"
    needs_circuit = True
    rules = (
        Rule("ISW301", "warning", "ambiguity group: faults no evidence separates",
             "Two or more single faults give the same distribution over the observables: no observation "
             "tells them apart; the health posteriors can only blame the group."),
        Rule("ISW302", "error", "fault indistinguishable from nominal operation",
             "A single fault gives the same distribution over the observables as no fault: it can never be "
             "detected."),
        Rule("ISW303", "warning", "fault impossible under the clamped flight rules",
             "P(fault, clamps) = 0: the flight rules exclude the fault, so it cannot be diagnosed."),
        Rule("ISW304", "note", "diagnosability method and result",
             "States the hypotheses, the observables, whether the comparison was exhaustive or by single "
             "and pairwise marginals, and the ambiguity groups."),
    )

    def run(self, ctx: VerifyContext) -> list[Finding]:
        model = ctx.model
        c = ctx.circuit()
        health = [i for i, v in enumerate(model.variables) if v.kind is Kind.HEALTH]
        if not health:
            raise SkipCheck("the model has no HEALTH nodes")
        if not ctx.facts.get("equivalence", {}).get("equivalent", False):
            raise SkipCheck("the circuit is not shown equivalent to the spec (see the equivalence check), "
                            "so probabilities computed on it prove nothing")
        obs = [i for i, v in enumerate(model.variables)
               if v.kind in (Kind.SENSOR, Kind.CMD) and v.clamp is None]
        clamps = {i: v.state_index(v.clamp) for i, v in enumerate(model.variables) if v.clamp is not None}
        hyps: list[tuple[str, dict[int, int]]] = [("nominal", {h: 0 for h in health})]
        for h in health:
            for s in range(1, model.variables[h].card):
                e = {g: 0 for g in health}
                e[h] = s
                hyps.append((f"{model.variables[h].name}={model.variables[h].states[s]}", e))
        base = [{**clamps, **e} for _, e in hyps]
        pe = _evaluate(c, model, base)
        leaf, words = field.pack_evidence(c, len(model.variables), base)       # exact: P(h, clamps) > 0 ?
        positive = field.unpack(field.evaluate_support(c, leaf, words), len(base))
        possible = [k for k in range(len(hyps)) if positive[k]]
        out: list[Finding] = []
        for k in range(len(hyps)):
            if k not in possible:
                h = _health_of(hyps[k][1])
                out.append(self.finding("ISW303", f"fault {hyps[k][0]} has probability 0 under the clamped "
                                        "flight rules", Location(span=model.variables[h].span,
                                                                 variable=model.variables[h].name)))
        n_obs_joint = 1
        for i in obs:
            n_obs_joint *= model.variables[i].card
        nodes = max(c.n_nodes, 1)
        exhaustive = (n_obs_joint <= ctx.options.max_observable_joint
                      and len(possible) * n_obs_joint * nodes <= WORK_BUDGET)
        inv = [{k: pow(int(pe[j][k]), -1, p) for k in possible if int(pe[j][k])} for j, p in enumerate(PRIMES)]
        singles = [{i: a} for i in obs for a in range(model.variables[i].card)]
        sig1 = self._signatures(c, model, base, possible, singles, inv)
        detected_by = _detected_by(model, obs, hyps, possible, sig1, _float_marginals(c, model, base, possible, obs))
        if exhaustive:
            cfgs = [dict(zip(obs, x)) for x in itertools.product(*(range(model.variables[i].card) for i in obs))]
            sig = self._signatures(c, model, base, possible, cfgs, inv)
            groups = _group(possible, sig)
            method = f"exhaustive over all {n_obs_joint} assignments of the {len(obs)} observables"
        else:
            sig = sig1
            groups = _group(possible, sig)
            pairs = [{i: a, j: b} for i, j in itertools.combinations(obs, 2)
                     for a in range(model.variables[i].card) for b in range(model.variables[j].card)]
            refined = []
            spent = len(possible) * len(singles) * nodes
            skipped_pairs = False
            for g in groups:
                if len(g) < 2:
                    refined.append(g)
                    continue
                if spent + len(g) * len(pairs) * nodes > WORK_BUDGET:
                    refined.append(g)
                    skipped_pairs = True
                    continue
                spent += len(g) * len(pairs) * nodes
                sig2 = self._signatures(c, model, base, g, pairs, inv)
                refined.extend(_group(g, {k: (sig[k], sig2[k]) for k in g}))
            groups = refined
            why = (f"{n_obs_joint} joint assignments are more than --max-observable-joint "
                   f"{ctx.options.max_observable_joint}" if n_obs_joint > ctx.options.max_observable_joint
                   else "the exhaustive comparison exceeds the work budget")
            method = (f"marginals of each of the {len(obs)} observables and of each of their "
                      f"{len(obs) * (len(obs) - 1) // 2} pairs ({why}); groups are faults no one or "
                      "two observations separate")
            if skipped_pairs:
                method += ("; for some groups the pairwise marginals exceeded the work budget, so those "
                           "groups are only 'not separated by any single observation'")
        ambiguous = [g for g in groups if len(g) > 1]
        for g in ambiguous:
            names = [hyps[k][0] for k in g]
            if 0 in g:
                for k in g:
                    if k == 0:
                        continue
                    h = _health_of(hyps[k][1])
                    var = model.variables[h]
                    out.append(self.finding("ISW302", f"fault {hyps[k][0]} gives the same distribution over the "
                                            f"observables as nominal operation: it is undetectable ({method})",
                                            Location(span=var.span, variable=var.name),
                                            "add a sensor that this fault changes"))
            else:
                h = _health_of(hyps[g[0]][1])
                var = model.variables[h]
                out.append(self.finding("ISW301", f"ambiguity group {{{', '.join(names)}}}: no evidence separates "
                                        f"these faults ({method})", Location(span=var.span, variable=var.name),
                                        "add a sensor that tells them apart, or accept the group"))
        ctx.facts[self.name] = {
            "hypotheses": [h for h, _ in hyps], "observables": [model.variables[i].name for i in obs],
            "clamped": [model.variables[i].name for i in clamps], "exhaustive": exhaustive, "method": method,
            "primes": list(PRIMES),
            "ambiguity_groups": [[hyps[k][0] for k in g] for g in ambiguous],
            "detected_by": detected_by,
        }
        separated = len(possible) - sum(len(g) for g in ambiguous)
        single = sum(1 for names in detected_by.values() if names)
        strongest = {f: d[0] for f, d in detected_by.items() if d}
        out.append(self.finding("ISW304", f"{len(hyps)} hypotheses (nominal + {len(hyps) - 1} single faults), "
                                f"{len(obs)} observables, {len(clamps)} clamped; {separated} told apart from all "
                                f"others, {len(ambiguous)} ambiguity group(s); {single} of {len(detected_by)} "
                                f"faults change the distribution of a single sensor (strongest: "
                                + "; ".join(f"{f}: {d[0]} {d[1]:.2g}" for f, d in sorted(strongest.items()))
                                + f"); "
                                f"method: {method}"))
        return out

    def _signatures(self, c, model, base, ks, cfgs, inv) -> dict[int, tuple]:
        """Per hypothesis, the normalised field images of P(cfg | h, clamps) for every cfg."""
        evid = []
        for k in ks:
            for cfg in cfgs:
                e = dict(base[k])
                e.update(cfg)
                evid.append(e)
        vals = _evaluate(c, model, evid)
        out = {}
        m = len(cfgs)
        for pos, k in enumerate(ks):
            sig = []
            for j, p in enumerate(PRIMES):
                if k not in inv[j]:         # P(h) > 0 but its image is 0 mod p: this prime cannot normalise
                    sig.append(None)
                    continue
                row = vals[j][pos * m:(pos + 1) * m]
                sig.append(tuple(int(x) * inv[j][k] % p for x in row))
            out[k] = tuple(sig)
        return out


def _evaluate(c, model, evidence: list[dict[int, int]]) -> list[np.ndarray]:
    """f(lambda(e)) for every evidence set, once per prime, in chunks."""
    from iswhm_dsl.ac.circuit import Op

    res = [[] for _ in PRIMES]
    ind = np.flatnonzero(c.op == Op.INDICATOR)
    params = np.flatnonzero(c.op == Op.PARAM)
    step = field.batch_size(c.n_nodes, CHUNK)
    for start in range(0, len(evidence), step):
        chunk = evidence[start:start + step]
        b = len(chunk)
        obs = np.full((len(model.variables), b), -1, dtype=np.int64)
        for t, e in enumerate(chunk):
            for v, s in e.items():
                obs[v, t] = s
        for j, p in enumerate(PRIMES):
            leaf: list = [None] * c.n_nodes
            for i in ind:
                v, s = int(c.ind_var[i]), int(c.ind_state[i])
                leaf[i] = ((obs[v] == -1) | (obs[v] == s)).astype(np.int64)
            for i in params:
                leaf[i] = field.to_field(c.param_exact[i], p)
            res[j].append(field.evaluate_circuit(c, leaf, p, b))
    return [np.concatenate(r) if r else np.zeros(0, dtype=np.int64) for r in res]


def _float_marginals(c, model, base, ks, obs) -> dict[int, np.ndarray]:
    """Per hypothesis, P(O_i = a | h, clamps) for every observable state, in float64 (magnitudes only)."""
    from iswhm_dsl.ac.circuit import Op

    singles = [(i, a) for i in obs for a in range(model.variables[i].card)]
    evid = [dict(base[k]) for k in ks]
    evid += [{**base[k], i: a} for k in ks for i, a in singles]
    params = {int(i): float(c.param_exact[i]) for i in np.flatnonzero(c.op == Op.PARAM)}
    ind = [(int(i), int(c.ind_var[i]), int(c.ind_state[i])) for i in np.flatnonzero(c.op == Op.INDICATOR)]
    parts = []
    step = field.batch_size(c.n_nodes, CHUNK)
    for start in range(0, len(evid), step):
        chunk = evid[start:start + step]
        obs_arr = np.full((len(model.variables), len(chunk)), -1, dtype=np.int64)
        for t, e in enumerate(chunk):
            for v, s in e.items():
                obs_arr[v, t] = s
        leaf: list = [None] * c.n_nodes
        for i, v, s in ind:
            leaf[i] = ((obs_arr[v] == -1) | (obs_arr[v] == s)).astype(np.float64)
        for i, x in params.items():
            leaf[i] = x
        parts.append(field.evaluate_float(c, leaf, len(chunk)))
    vals = np.concatenate(parts)
    out = {}
    m = len(singles)
    for pos, k in enumerate(ks):
        z = vals[pos]
        block = vals[len(ks) + pos * m: len(ks) + (pos + 1) * m]
        out[k] = block / z if z > 0 else np.zeros(m)
    return out


def _detected_by(model, obs, hyps, possible, sig, marg) -> dict[str, list]:
    """Per single fault, the SENSOR nodes whose own distribution differs (exactly) from nominal
    operation, with the largest change of one of its state probabilities (float), largest first.

    CMD nodes are left out of this list: their marginals can move with the fault only because the
    clamped flight rules act as evidence, which is not a reading that detects anything.
    """
    if 0 not in possible:
        return {}
    slices, start = [], 0
    for i in obs:
        if model.variables[i].kind is Kind.SENSOR:
            slices.append((model.variables[i].name, start, start + model.variables[i].card))
        start += model.variables[i].card
    out = {}
    for k in possible:
        if k == 0:
            continue
        found = [(name, float(np.max(np.abs(marg[k][a:b] - marg[0][a:b])))) for name, a, b in slices
                 if any(sig[k][j] is not None and sig[0][j] is not None and sig[k][j][a:b] != sig[0][j][a:b]
                        for j in range(len(PRIMES)))]
        found.sort(key=lambda t: (-t[1], t[0]))
        out[hyps[k][0]] = [[name, float(f"{d:.6g}")] for name, d in found]
    return out


def _group(ks, sig) -> list[list[int]]:
    groups: dict = {}
    for k in ks:
        groups.setdefault(sig[k], []).append(k)
    return sorted(groups.values())


def _health_of(e: dict[int, int]) -> int:
    for v, s in e.items():
        if s:
            return v
    return next(iter(e))
