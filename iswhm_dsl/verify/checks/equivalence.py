"""Equivalence (ISW5xx): the circuit's polynomial equals the network polynomial of the spec.

Two modes are checked. *Value mode*: indicators are symbols, every parameter its exact value — the
statement that matters at run time (same P(e) for every evidence). *Theta mode*: each CPT entry a
PARAM node stands for alone is a symbol too, which also catches a PARAM labelled with the wrong
entry. Method: exact sympy expansion when the joint has at most ``max_joint`` instantiations, else
Schwartz-Zippel identity testing over GF(2^61 - 1) against an independent variable-elimination
evaluator (:mod:`iswhm_dsl.verify.analysis.field_ve`); k trials per mode, error probability <= (d/p)^k with d
the larger of the two polynomials' total degrees (2n for theta mode, n for value mode; a circuit's
degree bound is computed from its nodes).
"""
from __future__ import annotations

import random

import numpy as np

from iswhm_dsl.verify.analysis import field, field_ve, polynomial
from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check
from iswhm_dsl.verify.context import VerifyContext

MODES = ("value", "theta")


class EquivalenceCheck(Check):
    name = "equivalence"
    title = "Circuit polynomial = network polynomial (Table 1)"
    needs_circuit = True
    rules = (
        Rule("ISW500", "note", "equivalence established",
             "States the method (sympy expansion or Schwartz-Zippel), modes and error probability bound."),
        Rule("ISW501", "error", "circuit polynomial differs from the network polynomial (exact)",
             "Exact sympy expansion found a monomial (a row of Table 1) whose coefficients differ."),
        Rule("ISW502", "error", "circuit polynomial differs from the network polynomial (identity test)",
             "At a random point of GF(2^61-1) the circuit and the reference variable elimination disagree; "
             "a disagreement is a proof that the polynomials differ."),
        Rule("ISW503", "error", "parameter labels disagree with the CPT entries",
             "With CPT entries as symbols the polynomials differ although the values agree: a PARAM node "
             "stands for the wrong entry (param_entries), so tables built from it would be mislabelled."),
        Rule("ISW504", "error", "equivalence could not be decided",
             "Neither method could run (reference factor too large, MAX nodes, a field denominator). "
             "Never reported as passed."),
    )

    def run(self, ctx: VerifyContext) -> list[Finding]:
        c = ctx.circuit()
        model = ctx.model
        opts = ctx.options
        file = ctx.options.circuit_path
        from iswhm_dsl.ac.circuit import Op

        if np.any(c.op == Op.MAX):
            return [self.finding("ISW504", "the circuit has MAX nodes; equivalence is defined for sum-product "
                                 "circuits", Location(file=file))]
        free = polynomial.free_entries(c, model)
        joint = polynomial.joint_size(model)
        facts = {"joint_instantiations": joint, "max_joint": opts.max_joint, "free_entries": len(free)}
        ctx.facts[self.name] = facts
        facts["equivalent"] = False
        if joint <= opts.max_joint:
            try:
                return self._sympy(ctx, c, free, facts)
            except polynomial.TooManyTerms as exc:
                facts["sympy_abandoned"] = str(exc)
        return self._schwartz_zippel(ctx, c, free, facts)

    # ---- exact ---------------------------------------------------------------------------------
    def _sympy(self, ctx, c, free, facts) -> list[Finding]:
        model = ctx.model
        file = ctx.options.circuit_path
        facts.update(method="sympy", modes=[], error_probability=0.0)
        out = []
        for mode in MODES:
            R = polynomial.Ring.build(model, free if mode == "theta" else set())
            want = polynomial.network_poly(model, R)
            cap = 4 * max(len(want), 1) + 64
            got = polynomial.circuit_poly(c, R, cap)
            facts["modes"].append(mode)
            facts[f"{mode}_terms"] = len(want)
            if got == want:
                continue
            a, b = dict(got.terms()), dict(want.terms())
            diff = sorted(m for m in set(a) | set(b) if a.get(m, 0) != b.get(m, 0))
            first = diff[0]
            code = "ISW501" if mode == "value" else "ISW503"
            if mode == "theta" and out:
                break                       # values already differ; labels add nothing
            out.append(self.finding(code, f"{mode} mode: {len(diff)} monomial(s) differ; first: "
                                    f"[{polynomial.decode_monomial(model, R, first)}] has coefficient "
                                    f"{a.get(first, 0)} in the circuit and {b.get(first, 0)} in the network "
                                    "polynomial", Location(file=file, table_row=_row_of(model, R, first)),
                                    "recompile the circuit from this spec"))
        if not out:
            facts["equivalent"] = True
            out.append(self.finding("ISW500", f"exact: the circuit polynomial equals the network polynomial "
                                    f"({facts['value_terms']} terms; modes {', '.join(facts['modes'])}; "
                                    "sympy expansion over QQ, error probability 0)", Location(file=file)))
        return out

    # ---- identity testing ----------------------------------------------------------------------
    def _schwartz_zippel(self, ctx, c, free, facts) -> list[Finding]:
        model = ctx.model
        file = ctx.options.circuit_path
        k = max(1, int(ctx.options.trials))
        p = field.P61
        rng = random.Random(ctx.options.seed)
        n = len(model.variables)
        facts.update(method="schwartz-zippel", prime="2^61-1", trials=k, seed=ctx.options.seed, modes=[])
        out: list[Finding] = []
        bounds = []
        names = {v.name: i for i, v in enumerate(model.variables)}
        hint = [names[x] for x in c.order if x in names]
        order = field_ve.elimination_order(model, (hint,))
        facts["reference_order_cost"] = list(field_ve.order_cost(model, order))
        for mode in MODES:
            use_theta = mode == "theta"
            point_free = free if use_theta else set()
            try:
                lam, theta, leaf = _random_point(model, c, point_free, rng, p, k)
                circ = field.evaluate_circuit(c, leaf, p, k)
                ref = _reference(model, lam, theta, p, k, order)
            except field_ve.TooLarge as exc:
                return [self.finding("ISW504", f"the reference evaluator cannot run: {exc}", Location(file=file),
                                     "raise --max-joint only if sympy can expand it; otherwise the model "
                                     "needs a smaller treewidth")]
            except ZeroDivisionError as exc:
                return [self.finding("ISW504", f"a parameter has no image in GF(p): {exc}", Location(file=file))]
            deg_net = 2 * n if use_theta else n
            deg = max(deg_net, _circuit_degree(c, point_free))
            bound = (deg / p) ** k
            bounds.append(bound)
            facts["modes"].append(mode)
            facts[f"{mode}_degree"] = deg
            facts[f"{mode}_error_probability"] = bound
            bad = [t for t in range(k) if int(circ[t]) != int(ref[t])]
            if bad:
                code = "ISW502" if mode == "value" else "ISW503"
                if mode == "theta" and out:
                    break
                where = _localise(model, c, order, p, rng) if mode == "value" else []
                facts[f"{mode}_differing_marginals"] = where
                if where:
                    first = min(where, key=lambda w: _topo_rank(model)[w])
                    more = f" (also: {', '.join(w for w in where if w != first)[:300]})" if len(where) > 1 else ""
                    tail = (f"; the single-variable marginal polynomial of {first!r} already differs{more}, so "
                            "look at its CPT's parameters and the products that use them first")
                    loc = Location(span=model[first].span, file=file, variable=first)
                elif mode == "value":
                    tail = ("; every normalised single-variable marginal agrees, so the difference couples "
                            "several variables or only scales the total mass")
                    loc = Location(file=file)
                else:
                    tail = ""
                    loc = Location(file=file)
                out.append(self.finding(code, f"{mode} mode: circuit and reference disagree at {len(bad)} of {k} "
                                        f"random points of GF(2^61-1) (seed {ctx.options.seed}, first trial "
                                        f"{bad[0]}): the polynomials differ (certain){tail}", loc,
                                        "recompile the circuit from this spec"))
        facts["error_probability"] = max(bounds) if bounds else 1.0
        if not out:
            facts["equivalent"] = True
            out.append(self.finding("ISW500", f"Schwartz-Zippel over GF(2^61-1): {k} trials per mode "
                                    f"({', '.join(facts['modes'])}), all agree with the reference variable "
                                    f"elimination; P(polynomials differ) <= (d/p)^k = {facts['error_probability']:.3g} "
                                    f"(d = {facts.get('theta_degree', facts.get('value_degree'))}, seed "
                                    f"{ctx.options.seed}; joint has {facts['joint_instantiations']} instantiations)",
                                    Location(file=file)))
        return out


def _reference(model, lam, theta, p, k, order):
    """The reference VE for k points, in groups of points so the largest factor x group stays bounded."""
    biggest = field_ve.order_cost(model, order)[0]
    if biggest > field_ve.MAX_FACTOR:
        raise field_ve.TooLarge(f"the reference elimination needs a factor of {biggest} entries "
                                f"(limit {field_ve.MAX_FACTOR})")
    step = field.batch_size(biggest, k, cells=1 << 24)
    out = []
    for a in range(0, k, step):
        b = min(k, a + step)
        out.append(field_ve.network_polynomial(model, [x[a:b] for x in lam], [t[a:b] for t in theta], p, b - a,
                                               order=order))
    return np.concatenate(out)


def _topo_rank(model) -> dict[str, int]:
    return {name: r for r, name in enumerate(model.topological_order())}


def _localise(model, c, order, p, rng, trials: int = 2) -> list[str]:
    """Variables whose normalised marginal sum_x lambda_x P(X = x) / P(all) differs between circuit
    and reference at random lambdas (exact parameters): where an engineer should look first.

    Normalising (comparing f_X(lambda) * F(1) with F_X(lambda) * f(1)) keeps a wrong total mass from
    making every variable look wrong; variables upstream of the defect keep their marginals. Runs in
    groups of variables so that circuit values and reference factors stay within memory limits.
    """
    n = len(model.variables)
    biggest = field_ve.order_cost(model, order)[0]
    group = max(1, min(field.batch_size(c.n_nodes, n * trials + 1), field.batch_size(biggest, n * trials + 1))
                // trials)
    bad: set[int] = set()
    for first in range(0, n, group):
        probe = list(range(first, min(n, first + group)))
        b = len(probe) * trials + 1                     # the last slot has every indicator at 1
        lam, theta, leaf = _random_point(model, c, set(), rng, p, b)
        owner = np.append(np.repeat(np.asarray(probe), trials), -1)
        for v in range(n):
            lam[v][owner != v] = 1
        from iswhm_dsl.ac.circuit import Op

        for i in np.flatnonzero(c.op == Op.INDICATOR):
            leaf[i] = lam[int(c.ind_var[i])][:, int(c.ind_state[i])].copy()
        try:
            circ = [int(x) for x in field.evaluate_circuit(c, leaf, p, b)]
            ref = [int(x) for x in field_ve.network_polynomial(model, lam, theta, p, b, order=order)]
        except (field_ve.TooLarge, MemoryError):
            return []
        zc, zr = circ[-1], ref[-1]
        bad.update(int(owner[t]) for t in range(b - 1) if circ[t] * zr % p != ref[t] * zc % p)
    return [model.variables[v].name for v in sorted(bad)]


def _random_point(model, c, free, rng, p, k):
    """Random lambdas for every indicator, random thetas for free entries, exact values elsewhere."""
    from iswhm_dsl.ac.circuit import Op

    lam = []
    for var in model.variables:
        a = np.empty((k, var.card), dtype=np.uint64)
        for t in range(k):
            for s in range(var.card):
                a[t, s] = rng.randrange(p)
        lam.append(a)
    theta = []
    for v, var in enumerate(model.variables):
        rows = len(var.cpt)
        a = np.empty((k, rows, var.card), dtype=np.uint64)
        for r, row in enumerate(var.cpt):
            for s, x in enumerate(row):
                if (v, r, s) in free:
                    for t in range(k):
                        a[t, r, s] = rng.randrange(p)
                else:
                    a[:, r, s] = field.to_field(x, p)
        theta.append(a)
    leaf: list = [None] * c.n_nodes
    ops = c.op.tolist()
    IND, PAR = int(Op.INDICATOR), int(Op.PARAM)
    for i in range(c.n_nodes):
        o = ops[i]
        if o == IND:
            leaf[i] = lam[int(c.ind_var[i])][:, int(c.ind_state[i])].copy()
        elif o == PAR:
            ent = c.param_entries[i]
            if len(ent) == 1 and ent[0] in free:
                v, r, s = ent[0]
                leaf[i] = theta[v][:, r, s].copy()
            else:
                leaf[i] = field.to_field(c.param_exact[i], p)
    return lam, theta, leaf


assert field.P61 < 2 ** 64           # residues fit the uint64 arrays above


def _circuit_degree(c, free) -> int:
    """Upper bound on the total degree of the circuit polynomial (leaf 1 if a symbol, MUL sums, ADD max)."""
    from iswhm_dsl.ac.circuit import Op

    deg = [0] * c.n_nodes
    offs, ch, ops = c.offsets.tolist(), c.children.tolist(), c.op.tolist()
    IND, PAR, MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.MUL)
    for i in range(c.n_nodes):
        o = ops[i]
        if o == IND:
            deg[i] = 1
        elif o == PAR:
            ent = c.param_entries[i]
            deg[i] = 1 if len(ent) == 1 and ent[0] in free else 0
        else:
            ds = [deg[k] for k in ch[offs[i]:offs[i + 1]]]
            deg[i] = sum(ds) if o == MUL else max(ds)
    return deg[c.root]


def _row_of(model, R, monom) -> int | None:
    """Index of the joint instantiation (Table 1 row, product order) a monomial's indicators spell."""
    by_gen = {k: key for key, k in R.lam.items()}
    x = {}
    for k, e in enumerate(monom):
        if e and k in by_gen:
            v, s = by_gen[k]
            if v in x or e != 1:
                return None
            x[v] = s
    if len(x) != len(model.variables):
        return None
    row = 0
    for v, var in enumerate(model.variables):
        row = row * var.card + x[v]
    return row
