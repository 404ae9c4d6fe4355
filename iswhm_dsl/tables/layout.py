"""Runtime tables: the constant arrays the generated C evaluator reads, built from a Circuit and a Target.

Layout: one row per node, the PARAM nodes first, then one INDICATOR per slot in slot order, then the inner
nodes in the circuit's stored topological order (:func:`leaves_first`; see docs/tables.md):

========== ============== ==============================================================================
array      length         meaning
========== ============== ==============================================================================
op         n              0 INDICATOR, 1 PARAM, 2 ADD, 3 MUL (contracts/circuit.md)
ofs        n + 1          CSR: the children of node i are child[ofs[i]:ofs[i+1]]
child      edges          child node indices (the circuit's deterministic order)
arg        n              INDICATOR: its slot; PARAM: its index in param; 0 for inner nodes
param      params         parameter values in the target's raw format, in node order
slot_node  slots          indicator node of every (variable, state), variable-major
var_slot   vars + 1       first slot of each variable (states of v are var_slot[v] .. var_slot[v+1]-1)
clamp      vars           clamped state of a flight-rule variable, -1 elsewhere
health     health vars    variable indices of the health outputs (HEALTH variables; all when none)
========== ============== ==============================================================================

Derived arrays (the schedules the C walks, re-derived and compared by :func:`parse_tables_c`; v and d
slots are the work-buffer words of :mod:`iswhm_dsl.tables.work_buffer`):

========== ============== ==============================================================================
clamped    clamped vars   the variables with a clamp (clamp >= 0), in order
up_child   edges          upward order (:attr:`Tables.up_order`): the v slots of each node's children
up_run_*   runs           per run of one (op, fan-in) storing into consecutive v slots: op, fan-in,
                          node count, first v slot
lk_ofs     vars + 1       the lookups (:meth:`Tables.lookups`: inner nodes whose value is a function of one
                          variable's evidence) of variable v are entries lk_ofs[v] .. lk_ofs[v+1]-1
lk_slot    lookups        each lookup's v slot
lk_vofs    vars + 1       where variable v's values start in lk_val
lk_val     words          per variable, one row per state, each the words of its lookups in order when
                          it is observed in that state: iswhm_observe copies one row
lk_none    lookups        each lookup's word when its variable is unobserved (every indicator ONE)
dn_self    scheduled      the downward schedule (:attr:`Tables.down`, root first): each node's d slot
dn_run_*   runs           per run of one code: the code (ADD, or MUL of one child: number of terms, | 1 << 6
                          when guarded; MUL: fan-in (bits 0-5), 1 << 7, bit 8 + j set when child j receives
                          a term) and the node count; all of it over each node's downward view
                          (:meth:`Tables.down_kids`)
dn_vc      MUL children   per scheduled MUL view of fan-in >= 2 and per guarded node: its guard's v slot
                          (:meth:`Tables.down_guard`), then the v slots of the view's children if it is a MUL
                          (a value no kernel uses: a nonzero parameter's slot, :meth:`Tables.down_reads`);
                          one more such slot at the end
dn_dc      terms          per term the child's d slot << 1, | 1 when it is the child's first term (q formats,
                          whose add is exact so a first term is added to the ZERO slot like any other:
                          the d slot alone)
post_d     slots          the d slot of every indicator slot (0: the ZERO word; unserved variables)
========== ============== ==============================================================================

The downward schedule is derived from ``derivatives``: "health" serves the derivatives (posteriors,
retracted marginals) of the health variables only, "all" those of every variable (contracts/fixedpoint.md,
Amendments: the pruned downward pass).

Each integer array uses the narrowest C type its values fit (:func:`ctype_for`). :meth:`Tables.check`
names the row of the first inconsistency; :func:`circuit_of` is the inverse (tables + the exact
parameters they were rounded from -> the Circuit they encode), used by ``iswhm verify --tables``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from iswhm_dsl.ac.circuit import Circuit, Op, make_circuit
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.targets.base import Target
from iswhm_dsl.tables.work_buffer import DLayout, VLayout, d_layout, v_layout

_IND, _PARAM, _ADD, _MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL)
# Upward kernel of a MUL node with an indicator child, listed first in up_child: ZERO when the
# indicator is, else the left fold of the other children in their order. Exact: an indicator is ONE or
# ZERO, and mul(ONE, x) = mul(x, ONE) = x, mul(0, x) = mul(x, 0) = 0 bit for bit in every target.
UP_MUL_SELECT = 6
DN_GUARD = 1 << 6                   # dn_run_code of a guarded ADD view (Tables.down_guard; fan-in <= 24 < 64)
CANONICAL_ARRAYS = ("op", "ofs", "child", "arg", "slot_node", "var_slot", "clamp", "health")
DOWN_ARRAYS = ("dn_self", "dn_run_code", "dn_run_n", "dn_vc", "dn_dc", "post_d")
CIRCUIT_ONLY = ("op", "ofs", "child", "arg", "slot_node")   # canonical rows the evaluator never reads (not in flash)
UP_ARRAYS = ("up_child", "up_run_op", "up_run_k", "up_run_n", "up_run_out")
LOOKUP_ARRAYS = ("lk_ofs", "lk_vofs", "lk_slot")          # integer rows of the observe-time lookups
LOOKUP_WORDS = ("lk_val", "lk_none")                      # and their target words
INIT_ARRAYS = ("clamped",)
DERIVED_ARRAYS = INIT_ARRAYS + DOWN_ARRAYS + UP_ARRAYS + LOOKUP_ARRAYS   # derived from the tables (checked on parse)
INT_ARRAYS = CANONICAL_ARRAYS + DERIVED_ARRAYS
MAX_MASK_FANIN = 24                 # dn_run_code is one 32-bit word per run (mask in bits 8-31)


class TablesError(IswhmError):
    """Tables that are inconsistent or cannot be built (E5xx)."""


def ctype_for(values) -> str:
    """Narrowest C99 fixed-width integer type holding every value (unsigned unless one is negative)."""
    lo = min(values, default=0)
    hi = max(values, default=0)
    if lo >= 0:
        for bits in (8, 16, 32):
            if hi < (1 << bits):
                return f"uint{bits}_t"
    else:
        for bits in (8, 16, 32):
            if -(1 << (bits - 1)) <= lo and hi < (1 << (bits - 1)):
                return f"int{bits}_t"
    raise TablesError.at("E502", f"table values {lo}..{hi} do not fit a 32-bit integer type")


CTYPE_BYTES = {"uint8_t": 1, "int8_t": 1, "uint16_t": 2, "int16_t": 2, "uint32_t": 4, "int32_t": 4}
# the posterior division's per-cycle state in the work buffer, by target kind (each target's CTarget.div_state)
DIV_STATE_BYTES = {"fixed": 5, "bfp": 4, "float": 0}


def c_identifier(name: str) -> str:
    """A C identifier prefix from a model name (lower case, [a-z0-9_], not starting with a digit)."""
    text = re.sub(r"[^0-9a-zA-Z_]", "_", name).lower().strip("_") or "model"
    if text[0].isdigit():
        text = "m_" + text
    return text


@dataclass(frozen=True)
class Tables:
    """Everything the generated C needs, as plain tuples (raw parameter values of ``target``)."""

    model: str                          # C identifier prefix
    target: Target
    op: tuple[int, ...]
    ofs: tuple[int, ...]
    child: tuple[int, ...]
    arg: tuple[int, ...]
    param: tuple                        # raw values (int, float, or (m, e))
    slot_node: tuple[int, ...]
    var_slot: tuple[int, ...]
    clamp: tuple[int, ...]
    health: tuple[int, ...]
    root: int
    floor_raw: int = 0                  # q formats: the below-floor flag threshold (raw f)
    var_names: tuple[str, ...] = ()
    var_states: tuple[tuple[str, ...], ...] = ()
    derivatives: str = "health"         # "health" | "all": whose derivatives the downward pass computes

    # ---- sizes ---------------------------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return len(self.op)

    @property
    def n_slots(self) -> int:
        return len(self.slot_node)

    @property
    def n_vars(self) -> int:
        return len(self.clamp)

    @property
    def exact_add(self) -> bool:
        """The target's add is exact (q formats: integers mod 2^w), so d sums do not depend on the order
        of their terms: the downward schedule may be reordered and a first term needs no flag."""
        return self.target.kind == "fixed"

    @property
    def n_health_states(self) -> int:
        """Posteriors iswhm_health_posteriors writes: the states of every health variable."""
        return sum(self.var_slot[v + 1] - self.var_slot[v] for v in self.health)

    @property
    def max_fanin(self) -> int:
        return max((self.ofs[i + 1] - self.ofs[i] for i in range(self.n_nodes)), default=1) or 1

    def ctype(self, name: str) -> str:
        return ctype_for(getattr(self, name))

    @property
    def served_vars(self) -> list[int] | None:
        """Variables whose derivatives the build computes (None: every variable)."""
        return list(self.health) if self.derivatives == "health" else None

    def needs(self) -> list[bool]:
        """needs[i]: node i is a served indicator or an inner node with a needed child."""
        served = range(self.n_vars) if self.served_vars is None else self.served_vars
        targets = {self.slot_node[s] for v in served for s in range(self.var_slot[v], self.var_slot[v + 1])}
        need = [False] * self.n_nodes
        for i, o in enumerate(self.op):
            if o == _IND:
                need[i] = i in targets
            elif o >= _ADD:
                need[i] = any(need[c] for c in self.child[self.ofs[i]:self.ofs[i + 1]])
        return need

    def kids(self, i: int) -> tuple[int, ...]:
        return self.child[self.ofs[i]:self.ofs[i + 1]]

    def _cached(self, key: str, make):
        value = self.__dict__.get(key)
        if value is None:
            value = make()
            object.__setattr__(self, key, value)
        return value

    @property
    def down(self) -> tuple[int, ...]:
        """The downward schedule: the needed inner nodes reachable from the root, from the root down
        (stored order reversed). An unreachable node's d is identically ZERO: it is skipped, exactly.

        q formats: by level instead (1 + the children's largest, leaves 0), highest first, then kernel
        (:meth:`down_key`), so nodes of one kernel form longer runs (rover: 51 instead of 71). A node still
        comes after every parent (a parent's level is higher), so its d is complete when it is read, and
        q addition is exact
        (integers mod 2^w), so every d receives the same sum in any order: the words are the contract's.
        bfp32 and float32 round each addition and keep the contract's order."""
        def make():
            need = self.needs()
            reach = [False] * self.n_nodes
            reach[self.root] = True
            for i in range(self.n_nodes - 1, -1, -1):
                if reach[i]:
                    for c in self.kids(i):
                        reach[c] = True
            order = [i for i in range(self.n_nodes - 1, -1, -1) if self.op[i] >= _ADD and need[i] and reach[i]]
            if self.exact_add:
                level = self.levels(lookups_as_leaves=False)
                pos = {i: k for k, i in enumerate(order)}
                order.sort(key=lambda i: (-level[i], self.down_key(i), pos[i]))
            return tuple(order)
        return self._cached("_down", make)

    def levels(self, lookups_as_leaves: bool) -> list[int]:
        """Per node 1 + its children's largest level, leaves 0 (and the :meth:`local_var` nodes, which the
        upward pass does not compute, when ``lookups_as_leaves``): a parent's level is above every
        child's it is computed from."""
        local = self.local_var() if lookups_as_leaves else None
        level = [0] * self.n_nodes
        for i, o in enumerate(self.op):
            if o >= _ADD and (local is None or local[i] < 0):
                level[i] = 1 + max(level[c] for c in self.kids(i))
        return level

    def down_key(self, i: int) -> tuple:
        """The downward kernel scheduled node ``i`` runs: (MUL view of fan-in >= 2, fan-in, needed-children
        positions) or (no, terms, guarded)."""
        kids, need = self.down_kids(i), self.needs_cached()
        pos = tuple(j for j, c in enumerate(kids) if need[c])
        if self.op[i] == _MUL and len(kids) >= 2:
            return (1, len(kids), pos)
        return (0, len(pos), self.down_lambda(i) is not None)

    def down_terms(self) -> list[list[int]]:
        """Per scheduled node, the positions in its downward view (:meth:`down_kids`) of the children that
        receive a derivative term."""
        need = self.needs()
        return [[j for j, c in enumerate(self.down_kids(i)) if need[c]] for i in self.down]

    def down_lambda(self, i: int) -> int | None:
        """The indicator scheduled node ``i``'s downward view leaves out: for a MUL node, its first
        indicator child that needs no derivative (its variable is not served), else None.

        Why the reduced view is the contract's sequence bit for bit. Let lambda = c_p; an indicator is
        exactly ONE or ZERO, and lambda gets no term.
        * v[lambda] = ZERO: every term of the node is for some c_j, j != p, and other_j is a fold over the
          other children, lambda among them; mul(0, x) = mul(x, 0) = 0 in every target, so each fold is
          ZERO from lambda on, other_j = ZERO, the term mul(d, 0) = 0 and add(d[c_j], 0) = d[c_j]: the node
          passes nothing down, exactly like a node whose d is ZERO (it still clears its own d slot and
          moves its cursors). lambda is the node's guard (:meth:`down_guard`).
        * v[lambda] = ONE: mul(ONE, x) = mul(x, ONE) = x bit for bit in every target (q15@F, q31@F: the
          product x * 2^F rounds back to x; float32: exact; bfp32: x's mantissa times 2^31, shift 31, no
          rounding bit), so a left fold with the factor ONE removed is the same word (pre over
          (a, lambda, b) = mul(mul(a, ONE), b) = mul(a, b)), and so is a right fold; a side whose only
          factor was lambda is ONE, and mul(ONE, S) = S is the other side alone. Hence for j != p the
          contract's other_j is bit for bit other_j' of the *reduced* node: the children without lambda,
          in their order, with the same needed children (e.g. (a, lambda, b, c): other_2 =
          mul(mul(a, lambda), c) = mul(a, c) = the reduced node's other_1; suf_0 = mul(lambda, mul(b, c)) =
          mul(b, c) = the reduced suf_0, so other_0 = the reduced other_0). The terms come in the same order, so
          every d[c_j] receives the same words in the same order. A reduced node of one child x: other =
          ONE (lambda alone), the term mul(d, ONE) = d: x gets d itself, like an ADD node's term.
        tests/tables/test_tables.py checks both cases against the emulation's own folds."""
        if self.op[i] != _MUL:
            return None
        need = self.needs_cached()
        return next((c for c in self.kids(i) if self.op[c] == _IND and not need[c]), None)

    def down_kids(self, i: int) -> tuple[int, ...]:
        """The downward view of scheduled node ``i``: its children without :meth:`down_lambda`."""
        kids = self.kids(i)
        lam = self.down_lambda(i)
        if lam is None:
            return kids
        p = kids.index(lam)
        return kids[:p] + kids[p + 1:]

    def down_guard(self, i: int) -> int | None:
        """The node whose v the kernel of scheduled node ``i`` tests first (ZERO: the node is skipped):
        :meth:`down_lambda`, or None (the kernel of a MUL view then tests :meth:`unread_slot`, never ZERO)."""
        return self.down_lambda(i)

    def needs_cached(self) -> list[bool]:
        return self._cached("_needs", self.needs)

    @property
    def up_order(self) -> tuple[int, ...]:
        """The upward order, :meth:`up_groups` concatenated."""
        return tuple(i for g in self.up_groups() for i in g)

    def up_groups(self) -> list[list[int]]:
        """The inner nodes the upward pass computes (all but the :meth:`local_var` ones, which are looked
        up when their variable is observed) sorted by (level, op, fan-in, temporary, index), level = 1 +
        the children's largest (leaves and local nodes 0), so every child comes before its parent and
        nodes of one kernel form long runs; cut where the key changes (each group stores into consecutive
        v slots). Each node's value is its own left fold, so any topological order gives the same values
        bit for bit."""
        def make():
            local = self.local_var()
            level = self.levels(lookups_as_leaves=True)
            keep = self.v_persistent()
            key = {i: (level[i], self.up_kernel(i), len(self.kids(i)), i not in keep)
                   for i in range(self.n_nodes) if self.op[i] >= _ADD and local[i] < 0}
            groups: list[list[int]] = []
            for i in sorted(key, key=lambda i: (key[i], i)):
                if groups and key[groups[-1][-1]] == key[i]:
                    groups[-1].append(i)
                else:
                    groups.append([i])
            return groups
        return self._cached("_up_groups", make)

    def up_kernel(self, i: int) -> int:
        """The upward kernel of inner node ``i``: ADD, MUL, or UP_MUL_SELECT for a MUL with an indicator child."""
        if self.op[i] == _MUL and any(self.op[c] == _IND for c in self.kids(i)):
            return UP_MUL_SELECT
        return self.op[i]

    def up_kids(self, i: int) -> tuple[int, ...]:
        """``i``'s children in the order its upward kernel reads them (UP_MUL_SELECT: the first indicator
        child first, then the others in their order)."""
        kids = self.kids(i)
        if self.up_kernel(i) != UP_MUL_SELECT:
            return kids
        j = next(j for j, c in enumerate(kids) if self.op[c] == _IND)
        return (kids[j],) + kids[:j] + kids[j + 1:]

    def local_var(self) -> tuple[int, ...]:
        """Per node: for an inner node whose subcircuit holds the indicators of one variable only, that
        variable, else -1. Such a node's value is a function of that variable's evidence alone (its
        indicators are all ONE, or ONE at the observed state and ZERO elsewhere), so it is tabulated per
        state (:meth:`lookup_schedule`) instead of computed by the upward pass. The rover: 211 of 749
        inner nodes, 266 of 1,513 upward operations."""
        def make():
            slot_var = [v for v in range(self.n_vars) for _ in range(self.var_slot[v], self.var_slot[v + 1])]
            mask = [0] * self.n_nodes
            out = [-1] * self.n_nodes
            for i, o in enumerate(self.op):
                if o == _IND:
                    mask[i] = 1 << slot_var[self.arg[i]]
                elif o >= _ADD:
                    m = 0
                    for c in self.kids(i):
                        m |= mask[c]
                    mask[i] = m
                    if m and m & (m - 1) == 0:
                        out[i] = m.bit_length() - 1
            return tuple(out)
        return self._cached("_local_var", make)

    def lookups(self) -> tuple[int, ...]:
        """The :meth:`local_var` nodes that need a v word, by variable then node: those read by a node the
        upward pass computes, by the downward pass (:meth:`v_persistent`), or the root. The others are
        never read (their value is folded into a lookup above them)."""
        def make():
            local = self.local_var()
            read = set(self.v_persistent())
            for i in range(self.n_nodes):
                if self.op[i] >= _ADD and local[i] < 0:
                    read.update(self.kids(i))
            return tuple(sorted((i for i in read if local[i] >= 0), key=lambda i: (local[i], i)))
        return self._cached("_lookups", make)

    def lookup_values(self, var: int, row: int) -> list:
        """The words of ``var``'s lookups when it is observed in state ``row`` (row = its state count:
        unobserved, every indicator ONE): each node's own left fold in the target's arithmetic, over
        parameters, ``var``'s indicators and the nodes below, exactly what the upward pass would store."""
        t = self.target
        local = self.local_var()
        a, b = self.var_slot[var], self.var_slot[var + 1]
        val: dict[int, object] = {}

        def value(c: int):
            o = self.op[c]
            if o == _PARAM:
                return self.param[self.arg[c]]
            if o == _IND:
                return t.one if row == b - a or self.arg[c] - a == row else t.zero
            if c not in val:                       # an inner node with no indicator below (a constant)
                val[c] = fold(c)
            return val[c]

        def fold(i: int):
            kids = self.kids(i)
            f = t.add if self.op[i] == _ADD else t.mul
            acc = value(kids[0])
            for c in kids[1:]:
                acc = f(acc, value(c))
            return acc

        for i in range(self.n_nodes):             # stored order: children first
            if local[i] == var:
                val[i] = fold(i)
        return [val[i] for i in self.lookups() if local[i] == var]

    def lookup_schedule(self) -> dict[str, tuple]:
        """``lk_ofs``, ``lk_slot``, ``lk_vofs`` and ``lk_val`` (see the module docstring)."""
        def make():
            local, vs = self.local_var(), self.v_layout().slot
            lk = self.lookups()
            per_var = [0] * self.n_vars
            for i in lk:
                per_var[local[i]] += 1
            ofs, vofs, vals, none = [0], [0], [], []
            for v, m in enumerate(per_var):
                ofs.append(ofs[-1] + m)
                card = self.var_slot[v + 1] - self.var_slot[v]
                if m:
                    for row in range(card):
                        vals.extend(self.lookup_values(v, row))
                    none.extend(self.lookup_values(v, card))
                vofs.append(len(vals))
            return {"lk_ofs": tuple(ofs), "lk_slot": tuple(vs[i] for i in lk), "lk_vofs": tuple(vofs),
                    "lk_val": tuple(vals), "lk_none": tuple(none)}
        return self._cached("_lookup_schedule", make)

    def v_persistent(self) -> frozenset[int]:
        """Inner values that must survive the upward pass: the root and those the downward pass reads."""
        return self._cached("_v_persistent", lambda: frozenset(
            {self.root} | {c for i, pos in zip(self.down, self.down_terms())
                           for j, c in enumerate(self.down_kids(i)) if self.down_reads(i, pos, j)}))

    def v_layout(self) -> VLayout:
        """v slots (work_buffer.v_layout): persistent for :meth:`v_persistent`, shared by liveness for
        the other inner values, one block of consecutive slots per upward group."""
        def make():
            return v_layout(len(self.param) + self.n_slots, [self.kids(i) for i in range(self.n_nodes)],
                            self.up_groups(), self.v_persistent() - set(self.lookups()), self.lookups())
        return self._cached("_v_layout", make)

    def down_reads(self, i: int, pos: list[int], j: int) -> bool:
        """Whether the downward pass needs v of child j of scheduled node i's downward view
        (:meth:`down_kids`; ``pos``: its children with a term). The guard (:meth:`down_guard`) is read
        too: a left-out indicator keeps its row anyway. A MUL view of two or more children forms the
        products of the other children; but no kernel uses v[c_j] in c_j's own term, so when c_j is the only child with a term its value need not survive the
        upward pass. The kernels still load that slot (zero tests, a uniform load), and whatever it
        holds the term is the same: the products for c_j leave it out, and a zero there only sends the
        node to iswhm_mul_down, where it counts as a zero child -- the only one: other_j is formed by
        the same two folds; or one more: another child is zero, so c_j's term is ZERO either way.
        ``dn_vc`` points such a load at :meth:`unread_slot`."""
        return self.op[i] == _MUL and len(self.down_kids(i)) >= 2 and pos != [j]

    def unread_slot(self) -> int:
        """The v slot the downward kernels load for a value they do not use (see :meth:`down_reads`) and
        the guard of a MUL view that has none (:meth:`down_guard`): a word that is never ZERO, so the load
        never sends a node to the slow zero path nor skips it -- a nonzero parameter, or when there is none
        one extra v slot past the layout's (:attr:`one_slot`) that iswhm_init sets to ONE."""
        if self.one_slot is not None:
            return self.one_slot
        return next(k for k, x in enumerate(self.param) if self.target.to_fraction(x) != 0)

    @property
    def one_slot(self) -> int | None:
        """The extra v slot holding ONE when no parameter is nonzero (else None: a parameter serves)."""
        def make():
            nonzero = any(self.target.to_fraction(x) != 0 for x in self.param)
            return -1 if nonzero else self.v_layout().n_slots
        slot = self._cached("_one_slot", make)
        return None if slot < 0 else slot

    def d_layout(self) -> DLayout:
        """d slots (work_buffer.d_layout) for the nodes that receive a derivative; served indicators
        keep theirs to the end."""
        def make():
            terms = [[self.down_kids(i)[j] for j in pos] for i, pos in zip(self.down, self.down_terms())]
            keep = {self.slot_node[s] for s in range(self.n_slots)}
            return d_layout(self.n_nodes, self.root, list(self.down), terms, keep)
        return self._cached("_d_layout", make)

    def down_schedule(self) -> dict[str, tuple[int, ...]]:
        """The downward pass as the C walks it, over each node's downward view (:meth:`down_kids`): per
        scheduled node ``dn_self`` (its d slot); per run of consecutive nodes with one code
        (``dn_run_code``, ``dn_run_n``: code and node count), the code being ADD: the number of terms (also
        a MUL view of one child: its term is d[i] too), | DN_GUARD when the view left out an indicator;
        MUL: fan-in | 1 << 7 | needed-children mask << 8; per MUL view of fan-in >= 2 and per guarded ADD
        view its guard's v slot (:meth:`down_guard`), then (MUL) the v slots of all the view's children
        (``dn_vc``, concatenated, and one unread slot at the end: the C's pointer to a node's children,
        one past its guard, stays within the array); per term the child's d slot << 1 | 1 when it is the child's first term
        (q formats: the d slot alone -- their add is exact, so ISWHM_PUT adds every term, the first into ZERO)
        (``dn_dc``, concatenated); per indicator slot the d slot the posterior reads (``post_d``, 0 = the
        never-written ZERO word)."""
        def make():
            vs, dl, unread = self.v_layout().slot, self.d_layout(), self.unread_slot()
            self_slot, code, vc, dc = [], [], [], []
            for i, pos, first in zip(self.down, self.down_terms(), dl.first):
                kids, g = self.down_kids(i), self.down_guard(i)
                self_slot.append(dl.slot[i])
                if self.op[i] == _MUL and len(kids) >= 2:
                    code.append(len(kids) | 1 << 7 | sum(1 << (8 + j) for j in pos))
                    vc.append(unread if g is None else vs[g])
                    vc.extend(vs[c] if self.down_reads(i, pos, j) else unread for j, c in enumerate(kids))
                elif g is not None:
                    code.append(len(pos) | DN_GUARD)
                    vc.append(vs[g])
                else:
                    code.append(len(pos))
                dc.extend(dl.slot[kids[j]] if self.exact_add else dl.slot[kids[j]] << 1 | int(f) for j, f in zip(pos, first))
            vc.append(unread)            # never read: the run loops' pointer, one past a guard, stays in the array
            runs: list[list[int]] = []
            for c in code:
                if runs and runs[-1][0] == c:
                    runs[-1][1] += 1
                else:
                    runs.append([c, 1])
            post = [dl.slot[node] for node in self.slot_node]
            return {"dn_self": tuple(self_slot), "dn_run_code": tuple(r[0] for r in runs),
                    "dn_run_n": tuple(r[1] for r in runs), "dn_vc": tuple(vc), "dn_dc": tuple(dc),
                    "post_d": tuple(post)}
        return self._cached("_down_schedule", make)

    def up_schedule(self) -> dict[str, tuple[int, ...]]:
        """The upward pass as runs over :attr:`up_order`: ``up_child`` (the v slots of every node's
        children, concatenated), and per run of consecutive nodes with one (op, fan-in) that store into
        consecutive v slots: ``up_run_op``, ``up_run_k``, ``up_run_n`` and ``up_run_out`` (its first slot)."""
        def make():
            vs = self.v_layout().slot
            runs: list[list[int]] = []
            for i in self.up_order:
                k, op = len(self.kids(i)), self.up_kernel(i)
                if runs and runs[-1][0] == op and runs[-1][1] == k and runs[-1][3] + runs[-1][2] == vs[i]:
                    runs[-1][2] += 1
                else:
                    runs.append([op, k, 1, vs[i]])
            return {"up_child": tuple(vs[c] for i in self.up_order for c in self.up_kids(i)),
                    "up_run_op": tuple(r[0] for r in runs), "up_run_k": tuple(r[1] for r in runs),
                    "up_run_n": tuple(r[2] for r in runs), "up_run_out": tuple(r[3] for r in runs)}
        return self._cached("_up", make)

    def __getattr__(self, name: str):
        if name in UP_ARRAYS:
            return self.up_schedule()[name]
        if name in DOWN_ARRAYS:
            return self.down_schedule()[name]
        if name in LOOKUP_ARRAYS or name in LOOKUP_WORDS:
            return self.lookup_schedule()[name]
        raise AttributeError(name)

    @property
    def clamped(self) -> tuple[int, ...]:
        """The variables with a flight-rule clamp, in order (iswhm_unobserve_all observes them)."""
        return tuple(v for v, c in enumerate(self.clamp) if c >= 0)

    @property
    def n_v(self) -> int:
        return self.v_layout().n_slots + (self.one_slot is not None)

    @property
    def n_d(self) -> int:
        return self.d_layout().n_slots

    @property
    def root_v(self) -> int:
        return self.v_layout().slot[self.root]

    @property
    def root_d(self) -> int:
        return self.d_layout().slot[self.root]

    @property
    def word_bytes(self) -> int:
        return {"q15": 2}.get(getattr(self.target, "base", ""), 8 if self.target.kind == "bfp" else 4)

    def flash_bytes(self) -> dict[str, int]:
        """Bytes of every const table (what goes to flash / .rodata)."""
        out = {name: len(getattr(self, name)) * CTYPE_BYTES[self.ctype(name)] for name in INT_ARRAYS
               if name not in CIRCUIT_ONLY}
        out["param"] = len(self.param) * self.word_bytes
        for name in LOOKUP_WORDS:
            out[name] = len(getattr(self, name)) * self.word_bytes
        return out

    def ram_bytes(self) -> dict[str, int]:
        """Bytes of the evaluator's static work buffer: v[] and d[] (slots by liveness, :meth:`v_layout`,
        :meth:`d_layout`), scratch, the observed state per variable, scalars (f, the posterior division's
        per-cycle reciprocal state (DIV_STATE_BYTES) and three flags)."""
        w = self.word_bytes
        obs = CTYPE_BYTES[ctype_for([-1, max((self.var_slot[v + 1] - self.var_slot[v] for v in range(self.n_vars)),
                                             default=1)])]
        return {"v": self.n_v * w, "d": self.n_d * w, "scratch": 2 * self.max_fanin * w,
                "observed": self.n_vars * obs, "scalars": w + DIV_STATE_BYTES[self.target.kind] + 3}

    def sizes(self) -> dict:
        flash, ram = self.flash_bytes(), self.ram_bytes()
        return {"flash": flash, "flash_total": sum(flash.values()), "ram": ram, "ram_total": sum(ram.values())}

    # ---- invariants ----------------------------------------------------------------------------
    def problems(self) -> list[str]:
        """Every inconsistency as a message naming the table and row (empty when consistent)."""
        out: list[str] = []
        n = self.n_nodes
        if len(self.ofs) != n + 1 or len(self.arg) != n:
            return [f"ofs has {len(self.ofs)} rows and arg {len(self.arg)}, expected {n + 1} and {n}"]
        if self.ofs[0] != 0 or self.ofs[-1] != len(self.child):
            out.append(f"ofs row 0 is {self.ofs[0]} and row {n} is {self.ofs[-1]}, expected 0 and {len(self.child)}")
        if len(self.var_slot) != self.n_vars + 1 or self.var_slot[0] != 0 or self.var_slot[-1] != self.n_slots:
            out.append(f"var_slot must run from 0 to {self.n_slots} over {self.n_vars + 1} rows")
        if not (0 <= self.root < n):
            out.append(f"root {self.root} is not a node")
        if out:
            return out
        slot_of_node: dict[int, int] = {}
        for s, node in enumerate(self.slot_node):
            if not (0 <= node < n) or self.op[node] != _IND:
                out.append(f"slot_node row {s}: node {node} is not an INDICATOR")
            elif self.arg[node] != s:
                out.append(f"slot_node row {s}: node {node} has arg {self.arg[node]}, expected slot {s}")
            slot_of_node[node] = s
        n_params = 0
        for i in range(n):
            a, b, o = self.ofs[i], self.ofs[i + 1], self.op[i]
            if b < a:
                out.append(f"ofs row {i + 1}: {b} is below row {i} ({a})")
                break
            if o in (_IND, _PARAM):
                if b != a:
                    out.append(f"node {i}: leaf {Op(o).name} has {b - a} children")
                if o == _PARAM:
                    if self.arg[i] != n_params:
                        out.append(f"arg row {i}: parameter index {self.arg[i]}, expected {n_params}")
                    n_params += 1
                elif i not in slot_of_node:
                    out.append(f"node {i}: INDICATOR not listed in slot_node")
            elif o in (_ADD, _MUL):
                if b == a:
                    out.append(f"node {i}: {Op(o).name} has no children")
                for e in range(a, b):
                    if not (0 <= self.child[e] < i):
                        out.append(f"child row {e} (node {i}): {self.child[e]} is not an earlier node")
                if self.arg[i] != 0:
                    out.append(f"arg row {i}: inner node has arg {self.arg[i]}, expected 0")
            else:
                out.append(f"op row {i}: unknown op {o}")
            if len(out) > 20:
                return out
        if n_params != len(self.param):
            out.append(f"param has {len(self.param)} rows, the PARAM nodes {n_params}")
        P, L = len(self.param), len(self.param) + self.n_slots
        for i in range(min(n, L)):
            want = _PARAM if i < P else _IND
            if self.op[i] != want or (self.arg[i] != (i if i < P else i - P)):
                out.append(f"op row {i}: the layout puts {'PARAM ' + str(i) if i < P else 'the indicator of slot ' + str(i - P)} "
                           "here (parameters, then indicators in slot order, then inner nodes)")
                break
        for i in range(L, n):
            if self.op[i] < _ADD:
                out.append(f"op row {i}: leaf after the inner nodes began at row {L}")
                break
        for v, c in enumerate(self.clamp):
            card = self.var_slot[v + 1] - self.var_slot[v]
            if card <= 0:
                out.append(f"var_slot row {v + 1}: variable {v} has no states")
            if not (-1 <= c < card):
                out.append(f"clamp row {v}: state {c} out of range -1..{card - 1}")
        for k, v in enumerate(self.health):
            if not (0 <= v < self.n_vars):
                out.append(f"health row {k}: variable {v} out of range")
        if self.derivatives not in ("health", "all"):
            out.append(f"derivatives is {self.derivatives!r}, expected 'health' or 'all'")
        elif self.max_fanin > MAX_MASK_FANIN:
            out.append(f"a node has {self.max_fanin} children; the downward schedule's masks hold {MAX_MASK_FANIN}")
        if self.var_states and [len(s) for s in self.var_states] != [
                self.var_slot[v + 1] - self.var_slot[v] for v in range(self.n_vars)]:
            out.append("var_slot does not match the variables' state counts")
        return out

    def check(self) -> "Tables":
        """Raise :class:`TablesError` (E500) naming the first inconsistent rows; return self."""
        problems = self.problems()
        if problems:
            shown = "; ".join(problems[:5]) + (f"; and {len(problems) - 5} more" if len(problems) > 5 else "")
            raise TablesError.at("E500", f"inconsistent tables: {shown}")
        return self


def build_tables(circuit: Circuit, target: Target, model_name: str, clamps: dict[int, int] | None = None,
                 health: list[int] | None = None, floor_raw: int = 0, derivatives: str = "health") -> Tables:
    """Tables for ``circuit`` on ``target`` (parameters converted with the target's exact rounding);
    ``derivatives`` "health" prunes the downward pass to the health variables' derivatives, "all" keeps
    every variable's (e.g. retracted marginals of observed sensors for sensor validation)."""
    if np.any(circuit.op > _MUL):
        raise TablesError.at("E501", "runtime tables are built from sum-product circuits (this one has MAX nodes)")
    n = circuit.n_nodes
    if circuit.root != n - 1:
        raise TablesError.at("E501", f"the root must be the last node (it is node {circuit.root} of {n})")
    for i in np.flatnonzero(circuit.op == _PARAM).tolist():
        try:
            target.from_fraction(circuit.param_exact[i])
        except OverflowError:
            raise TablesError.at("E503", f"node {i}: parameter {circuit.param_exact[i]} does not fit {target.name}",
                                 hint="use a q format with fewer fractional bits, or bfp32") from None
    circuit = leaves_first(circuit)
    op = tuple(int(x) for x in circuit.op.tolist())
    slots = [(v, s) for v, states in enumerate(circuit.var_states) for s in range(len(states))]
    slot_index = {vs: k for k, vs in enumerate(slots)}
    arg = [0] * n
    params = []
    for i in range(n):
        if op[i] == _IND:
            arg[i] = slot_index[(int(circuit.ind_var[i]), int(circuit.ind_state[i]))]
        elif op[i] == _PARAM:
            arg[i] = len(params)
            params.append(target.from_fraction(circuit.param_exact[i]))
    var_slot = [0]
    for states in circuit.var_states:
        var_slot.append(var_slot[-1] + len(states))
    clamp = [-1] * len(circuit.var_names)
    for v, s in (clamps or {}).items():
        clamp[v] = int(s)
    health = list(range(len(circuit.var_names))) if not health else list(health)
    t = Tables(c_identifier(model_name), target, op, tuple(int(x) for x in circuit.offsets.tolist()),
               tuple(int(x) for x in circuit.children.tolist()), tuple(arg), tuple(params),
               tuple(circuit.indicator(v, s) for v, s in slots), tuple(var_slot), tuple(clamp), tuple(health),
               int(circuit.root), int(floor_raw), tuple(circuit.var_names), tuple(circuit.var_states), derivatives)
    return t.check()


def leaves_first(circuit: Circuit) -> Circuit:
    """The same circuit with PARAM nodes first (in their order), then every indicator in slot order, then the
    inner nodes in their order: still topological, and the evaluation sequence is unchanged (the inner
    nodes keep their relative order, so every fold and every d accumulation happens in the same order)."""
    op = circuit.op.tolist()
    n = len(op)
    params = [i for i in range(n) if op[i] == _PARAM]
    inds = [circuit.indicator(v, s) for v, states in enumerate(circuit.var_states) for s in range(len(states))]
    inner = [i for i in range(n) if op[i] >= _ADD]
    order = params + inds + inner
    if order == list(range(n)):
        return circuit
    if len(order) != n or min(inds, default=0) < 0:
        raise TablesError.at("E501", "the circuit needs exactly one indicator per (variable, state)")
    new = {old: k for k, old in enumerate(order)}
    offs, ch = circuit.offsets.tolist(), circuit.children.tolist()
    kids = [tuple(new[c] for c in ch[offs[i]:offs[i + 1]]) for i in order]
    ind = {new[i]: (int(circuit.ind_var[i]), int(circuit.ind_state[i])) for i in inds}
    par = {new[i]: (circuit.param_exact[i], circuit.param_entries[i]) for i in params}
    return make_circuit([op[i] for i in order], kids, ind, par, new[circuit.root], circuit.var_names,
                        circuit.var_states, circuit.order, circuit.width)


def first_difference(a: Tables, b: Tables) -> str | None:
    """The first table row where two tables differ ("param row 17: 12345 != 12346"), or None."""
    for name in ("op", "ofs", "child", "arg", "param", "slot_node", "var_slot", "clamp", "health"):
        x, y = getattr(a, name), getattr(b, name)
        for k in range(max(len(x), len(y))):
            if k >= len(x) or k >= len(y) or not same_word(x[k], y[k]):
                xs = x[k] if k < len(x) else "(missing)"
                ys = y[k] if k < len(y) else "(missing)"
                return f"{name} row {k}: {xs} != {ys}"
    for name in ("root", "floor_raw", "model", "derivatives"):
        if getattr(a, name) != getattr(b, name):
            return f"{name}: {getattr(a, name)} != {getattr(b, name)}"
    if a.target.name != b.target.name:
        return f"target: {a.target.name} != {b.target.name}"
    return None


def same_word(x, y) -> bool:
    if isinstance(x, float) or isinstance(y, float) or isinstance(x, np.floating):
        return np.float32(x).tobytes() == np.float32(y).tobytes()
    return x == y


def circuit_of(tables: Tables, exact_params: list[Fraction] | None = None,
               param_entries: list[tuple] | None = None) -> Circuit:
    """The Circuit the tables encode.

    Parameters take ``exact_params`` (the exact values the tables were rounded from, e.g. from the
    shipped circuit JSON) when given, else the exact value of each raw word.
    """
    t = tables
    n = t.n_nodes
    kids = [tuple(t.child[t.ofs[i]:t.ofs[i + 1]]) for i in range(n)]
    slot_vs = [(v, s - t.var_slot[v]) for v in range(t.n_vars) for s in range(t.var_slot[v], t.var_slot[v + 1])]
    ind = {}
    params = {}
    for i in range(n):
        if t.op[i] == _IND:
            ind[i] = slot_vs[t.arg[i]]
        elif t.op[i] == _PARAM:
            k = t.arg[i]
            x = exact_params[k] if exact_params is not None else t.target.to_fraction(t.param[k])
            params[i] = (x, param_entries[k] if param_entries is not None else ())
    names = t.var_names or tuple(f"v{k}" for k in range(t.n_vars))
    states = t.var_states or tuple(tuple(str(s) for s in range(t.var_slot[v + 1] - t.var_slot[v]))
                                   for v in range(t.n_vars))
    return make_circuit(t.op, kids, ind, params, t.root, names, states)


__all__ = ["Tables", "TablesError", "build_tables", "c_identifier", "circuit_of", "ctype_for", "first_difference", "same_word"]
