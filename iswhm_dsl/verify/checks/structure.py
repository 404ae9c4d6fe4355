"""Circuit structure (ISW4xx): the circuit file is usable, decomposable, smooth and accounts for the spec.

Checked on the circuit as loaded from disk (``--circuit``) or compiled and round-tripped through
JSON: invariants (topological order, CSR arrays, one indicator per (variable, state)), the model it
was compiled from, that every non-indicator node is reachable from the root, decomposability
(children of a MUL mention disjoint variable sets), smoothness (children of an ADD mention the same
variables, the root mentions all), and that the PARAM nodes cover the CPT entries exactly once with
exactly the right value. "Mentions" = the variables of the indicators below a node.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from iswhm_dsl.verify.findings import Finding, Location, Rule
from iswhm_dsl.verify.check_base import Check
from iswhm_dsl.verify.context import VerifyContext

PER_CODE_LIMIT = 20    # findings of one code beyond this are summarised in one line


class StructureCheck(Check):
    name = "structure"
    title = "Arithmetic-circuit structure"
    rules = (
        Rule("ISW400", "error", "circuit unreadable or not compilable",
             "The circuit file parses as iswhm-ac/1 JSON (or the spec compiles)."),
        Rule("ISW401", "error", "circuit invariant broken",
             "Flat-array invariants of the circuit (Circuit.problems()): CSR offsets, topological order, leaf data."),
        Rule("ISW402", "warning", "node unreachable from the root",
             "Every ADD/MUL/PARAM node is used by the output; dead nodes waste memory on board."),
        Rule("ISW403", "error", "circuit compiled from a different model",
             "The circuit's variables and states are the spec's, in the same order."),
        Rule("ISW404", "error", "indicator missing or duplicated",
             "There is exactly one indicator node per (variable, state), so every evidence can be entered."),
        Rule("ISW405", "error", "non-decomposable product",
             "The children of a MUL node mention pairwise disjoint sets of variables."),
        Rule("ISW406", "error", "non-smooth sum",
             "The children of an ADD node mention the same set of variables."),
        Rule("ISW407", "error", "parameter value differs from its CPT entry",
             "A PARAM node's exact value equals every CPT entry it stands for."),
        Rule("ISW408", "error", "CPT entry not accounted for",
             "Every CPT entry other than 0 and 1 (pruned / folded) whose parent configuration is possible "
             "is stood for by a PARAM node reachable from the root."),
        Rule("ISW409", "error", "CPT entry stood for by several PARAM nodes",
             "Each CPT entry is represented once (shared equal values share one node)."),
        Rule("ISW410", "error", "parameter entry does not exist",
             "A PARAM node's (variable, row, state) entries exist in the model's CPTs."),
        Rule("ISW411", "error", "MAX node in a sum-product circuit",
             "Posterior circuits use ADD and MUL only; MAX belongs to MPE circuits."),
        Rule("ISW412", "error", "variable not mentioned by the root",
             "The output mentions every variable, so the polynomial has an indicator of each in every term."),
    )

    def run(self, ctx: VerifyContext) -> list[Finding]:
        out = [f for f in ctx.circuit_findings()]
        c = ctx.circuit()
        if c is None:
            return out
        model = ctx.model
        file = ctx.options.circuit_path
        from iswhm_dsl.ac.circuit import Op

        n = c.n_nodes
        ops = c.op.tolist()                 # plain ints: enum lookups in a per-node loop are slow
        offs, ch = c.offsets.tolist(), c.children.tolist()
        ind_var = c.ind_var.tolist()
        IND, PAR, ADD, MUL, MAX = (int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL), int(Op.MAX))
        names = c.var_names

        def node(i: int, **kw) -> Location:
            return Location(span=ctx.node_span(int(i)), file=file, node=int(i), **kw)

        # reachability from the root (explicit stack)
        reach = np.zeros(n, dtype=bool)
        stack = [c.root]
        while stack:
            i = stack.pop()
            if reach[i]:
                continue
            reach[i] = True
            stack.extend(k for k in ch[offs[i]:offs[i + 1]] if not reach[k])
        dead = [i for i in range(n) if not reach[i] and ops[i] != IND]
        if dead:
            out.append(self.finding("ISW402", f"{len(dead)} node(s) unreachable from the root "
                                    f"(first: {dead[0]}, {Op(int(ops[dead[0]])).name})", node(dead[0])))
        # mentioned variables as bitmasks, bottom-up in topological order
        mask = [0] * n
        counts: dict[str, int] = {}
        reach_list = reach.tolist()
        for i in range(n):
            o = ops[i]
            if o == IND:
                mask[i] = 1 << ind_var[i]
                continue
            if o == PAR:
                continue
            kids = ch[offs[i]:offs[i + 1]]
            if o == MAX:
                self._add(out, counts, "ISW411", f"node {i} is a MAX node", node(i))
            acc = 0
            for k in kids:
                m = mask[k]
                if o == MUL and acc & m and reach_list[i]:
                    shared = _names(acc & m, names)
                    self._add(out, counts, "ISW405", f"MUL node {i}: child {int(k)} mentions "
                              f"{shared} that another child also mentions", node(i, variable=shared[0]),
                              "a product of sub-circuits over the same variable double-counts it")
                acc |= m
            if o == ADD and reach_list[i]:
                for k in kids:
                    if mask[k] != acc:
                        missing = _names(acc & ~mask[k], names)
                        self._add(out, counts, "ISW406", f"ADD node {i}: child {int(k)} does not mention "
                                  f"{missing}", node(i, variable=missing[0]),
                                  "each term of a sum must cover the same variables")
                        break
            mask[i] = acc
        everything = (1 << len(names)) - 1
        if mask[c.root] != everything:
            for v in _names(everything & ~mask[c.root], names)[:PER_CODE_LIMIT]:
                out.append(self.finding("ISW412", f"the root mentions no indicator of {v!r}",
                                        node(c.root, variable=v)))
        out.extend(self._params(c, model, reach, file, counts, ctx))
        for code, k in sorted(counts.items()):
            if k > PER_CODE_LIMIT:
                out.append(self.finding(code, f"... and {k - PER_CODE_LIMIT} more {code} findings",
                                        Location(file=file)))
        return out

    def _add(self, out: list, counts: dict, code: str, message: str, loc: Location, hint: str = "") -> None:
        counts[code] = counts.get(code, 0) + 1
        if counts[code] <= PER_CODE_LIMIT:
            out.append(self.finding(code, message, loc, hint))

    def _params(self, c, model, reach, file, counts, ctx) -> list[Finding]:
        """PARAM nodes against the CPTs: values exact, entries existing, every entry covered once."""
        from iswhm_dsl.ac.circuit import Op

        out: list[Finding] = []
        covered: dict[tuple[int, int, int], int] = {}
        variables = model.variables
        for i in np.flatnonzero(c.op == Op.PARAM):
            i = int(i)
            if not reach[i]:
                continue
            value = c.param_exact[i]
            for (v, r, s) in c.param_entries[i]:
                if not (0 <= v < len(variables)) or not (0 <= r < len(variables[v].cpt)) \
                        or not (0 <= s < variables[v].card):
                    self._add(out, counts, "ISW410", f"PARAM node {i} stands for entry ({v}, {r}, {s}), "
                              "which the model does not have", Location(span=ctx.node_span(i), file=file, node=i))
                    continue
                var = variables[v]
                want = Fraction(var.cpt[r][s])
                loc = Location(span=ctx.node_span(i), file=file, node=i, variable=var.name, row=r)
                if value != want:
                    self._add(out, counts, "ISW407", f"PARAM node {i} has value {value} but "
                              f"P({var.name}={var.states[s]} | row {r}) is {want}", loc,
                              "the circuit file was edited or compiled from another version of the spec")
                if (v, r, s) in covered and covered[(v, r, s)] != i:
                    self._add(out, counts, "ISW409", f"entry P({var.name}={var.states[s]} | row {r}) is stood "
                              f"for by PARAM nodes {covered[(v, r, s)]} and {i}", loc)
                covered.setdefault((v, r, s), i)
        missing = [(v, r, s) for v, var in enumerate(variables) for r, row in enumerate(var.cpt)
                   for s, x in enumerate(row) if x not in (0, 1) and (v, r, s) not in covered]
        possible = _rows_possible(c, model, sorted({(v, r) for v, r, _ in missing}))
        for v, r, s in missing:
            if not possible[(v, r)]:
                continue            # P(parents = row) = 0: every term with this entry vanishes (pruned)
            var = variables[v]
            self._add(out, counts, "ISW408", f"entry P({var.name}={var.states[s]} | row {r}) = {var.cpt[r][s]} "
                      "is stood for by no PARAM node reachable from the root, although its parent "
                      "configuration is possible", Location(span=var.row_span(r), variable=var.name, row=r))
        return out


def _rows_possible(c, model, rows: list[tuple[int, int]]) -> dict[tuple[int, int], bool]:
    """For CPT rows (var, row): is P(parents = that row's configuration) > 0?

    Decided exactly on the circuit at the indicators of the parent configuration, by positivity
    (OR for sums, AND for products, bit-parallel; see :func:`field.evaluate_support`). The circuit is
    trusted here only together with the equivalence check, which proves it computes the network
    polynomial.
    """
    from iswhm_dsl.verify.analysis import field

    if not rows:
        return {}
    idx = {v.name: i for i, v in enumerate(model.variables)}
    evidence = []
    for v, r in rows:
        var = model.variables[v]
        cfg, rest = {}, r
        for p in reversed(var.parents):
            q = idx[p]
            cfg[q] = rest % model.variables[q].card
            rest //= model.variables[q].card
        evidence.append(cfg)
    leaf, words = field.pack_evidence(c, len(model.variables), evidence)
    result = field.unpack(field.evaluate_support(c, leaf, words), len(rows))
    return {row: bool(result[k]) for k, row in enumerate(rows)}


def _names(mask: int, names: tuple[str, ...]) -> list[str]:
    out = []
    i = 0
    while mask:
        if mask & 1:
            out.append(names[i])
        mask >>= 1
        i += 1
    return out
