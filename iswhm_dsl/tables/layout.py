"""Runtime tables: the constant arrays the generated C evaluator reads, built from a Circuit and a Target.

Layout: one row per node, the PARAM nodes first, then one INDICATOR per slot in slot order, then the inner
nodes in the circuit's stored topological order (:func:`leaves_first`; see docs/tables.md):

========== ============== ==============================================================================
array      length         meaning
========== ============== ==============================================================================
op         n              0 INDICATOR, 1 PARAM, 2 ADD, 3 MUL (docs/tables.md)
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
up_child   edges          upward order (:attr:`Schedule.up_order`): the v slots of each node's children
up_run_*   runs           per run of one (op, fan-in) storing into consecutive v slots: op, fan-in,
                          node count, first v slot
lk_ofs     vars + 1       the lookups (:attr:`Schedule.lookups`: inner nodes whose value is a function of one
                          variable's evidence) of variable v are entries lk_ofs[v] .. lk_ofs[v+1]-1
lk_slot    lookups        each lookup's v slot
lk_vofs    vars + 1       where variable v's values start in lk_val
lk_val     words          per variable, one row per state, each the words of its lookups in order when
                          it is observed in that state: iswhm_observe copies one row
lk_none    lookups        each lookup's word when its variable is unobserved (every indicator ONE)
dn_self    scheduled      the downward schedule (:attr:`Schedule.down`, root first): each node's d slot
dn_run_*   runs           per run of one code: the code (ADD, or MUL of one child: number of terms, | 1 << 6
                          when guarded; MUL: fan-in (bits 0-5), 1 << 7, bit 8 + j set when child j receives
                          a term) and the node count; all of it over each node's downward view
                          (:meth:`Schedule.down_kids`)
dn_vc      MUL children   per scheduled MUL view of fan-in >= 2 and per guarded node: its guard's v slot
                          (:meth:`Schedule.down_guard`), then the v slots of the view's children if it is a MUL
                          (a value no kernel uses: a nonzero parameter's slot, :meth:`Schedule.down_reads`);
                          one more such slot at the end
dn_dc      terms          per term the child's d slot << 1, | 1 when it is the child's first term (q formats,
                          whose add is exact so a first term is added to the ZERO slot like any other:
                          the d slot alone)
post_d     slots          the d slot of every indicator slot (0: the ZERO word; unserved variables)
========== ============== ==============================================================================

The downward schedule is derived from ``derivatives``: "health" serves the derivatives (posteriors,
retracted marginals) of the health variables only, "all" those of every variable (docs/fixed-point.md,
the operation sequence: pruned downward).

Each integer array uses the narrowest C type its values fit (:func:`ctype_for`). :meth:`Tables.check`
names the row of the first inconsistency; :func:`circuit_of` is the inverse (tables + the exact
parameters they were rounded from -> the Circuit they encode), used by ``iswhm verify --tables``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from operator import attrgetter

import numpy as np

from iswhm_dsl.ac.circuit import Circuit, Op, make_circuit
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.targets.base import Target
from iswhm_dsl.tables.schedule import Schedule

_IND, _PARAM, _ADD, _MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL)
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
# the posterior division's per-cycle state in the work buffer, by target kind (each C target's div_state)


def c_identifier(name: str) -> str:
    """A C identifier prefix from a model name (lower case, [a-z0-9_], not starting with a digit)."""
    text = re.sub(r"[^0-9a-zA-Z_]", "_", name).lower().strip("_") or "model"
    if text[0].isdigit():
        text = "m_" + text
    return text


@dataclass
class Tables:
    """Everything the generated C needs, as plain tuples (raw parameter values of ``target``); the
    derived arrays come from :attr:`schedule`, computed once, so the fields are not to be changed."""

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
        return self.target.exact_add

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

    def kids(self, i: int) -> tuple[int, ...]:
        return self.child[self.ofs[i]:self.ofs[i + 1]]

    @cached_property
    def schedule(self) -> Schedule:
        """The schedules the C walks (upward runs, pruned downward pass, lookups), derived once on first use."""
        return Schedule(self)

    # ---- the derived arrays and sizes of the C, by their names there (from :attr:`schedule`) ---------
    down = property(attrgetter("schedule.down"))
    up_child = property(attrgetter("schedule.up.up_child"))
    up_run_op = property(attrgetter("schedule.up.up_run_op"))
    up_run_k = property(attrgetter("schedule.up.up_run_k"))
    up_run_n = property(attrgetter("schedule.up.up_run_n"))
    up_run_out = property(attrgetter("schedule.up.up_run_out"))
    dn_self = property(attrgetter("schedule.dn.dn_self"))
    dn_run_code = property(attrgetter("schedule.dn.dn_run_code"))
    dn_run_n = property(attrgetter("schedule.dn.dn_run_n"))
    dn_vc = property(attrgetter("schedule.dn.dn_vc"))
    dn_dc = property(attrgetter("schedule.dn.dn_dc"))
    post_d = property(attrgetter("schedule.dn.post_d"))
    lk_ofs = property(attrgetter("schedule.lk.lk_ofs"))
    lk_vofs = property(attrgetter("schedule.lk.lk_vofs"))
    lk_slot = property(attrgetter("schedule.lk.lk_slot"))
    lk_val = property(attrgetter("schedule.lk.lk_val"))
    lk_none = property(attrgetter("schedule.lk.lk_none"))
    one_slot = property(attrgetter("schedule.one_slot"))
    n_v = property(attrgetter("schedule.n_v"))
    n_d = property(attrgetter("schedule.n_d"))
    root_v = property(attrgetter("schedule.root_v"))
    root_d = property(attrgetter("schedule.root_d"))

    @property
    def clamped(self) -> tuple[int, ...]:
        """The variables with a flight-rule clamp, in order (iswhm_unobserve_all observes them)."""
        return tuple(v for v, c in enumerate(self.clamp) if c >= 0)

    @property
    def word_bytes(self) -> int:
        return self.target.word_bytes

    @property
    def div_state_bytes(self) -> int:
        """Bytes of the posterior division's per-cycle state: the fields the target's C declares."""
        return sum(CTYPE_BYTES[field.split()[0]] for field in self.target.c.div_state)

    def flash_bytes(self) -> dict[str, int]:
        """Bytes of every const table (what goes to flash / .rodata)."""
        out = {name: len(getattr(self, name)) * CTYPE_BYTES[self.ctype(name)] for name in INT_ARRAYS
               if name not in CIRCUIT_ONLY}
        out["param"] = len(self.param) * self.word_bytes
        for name in LOOKUP_WORDS:
            out[name] = len(getattr(self, name)) * self.word_bytes
        return out

    def ram_bytes(self) -> dict[str, int]:
        """Bytes of the evaluator's static work buffer: v[] and d[] (slots by liveness, :attr:`Schedule.v_layout`,
        :attr:`Schedule.d_layout`), scratch, the observed state per variable, scalars (f, the posterior division's
        per-cycle reciprocal state (:attr:`div_state_bytes`) and three flags)."""
        w = self.word_bytes
        obs = CTYPE_BYTES[ctype_for([-1, max((self.var_slot[v + 1] - self.var_slot[v] for v in range(self.n_vars)),
                                             default=1)])]
        return {"v": self.n_v * w, "d": self.n_d * w, "scratch": 2 * self.max_fanin * w,
                "observed": self.n_vars * obs, "scalars": w + self.div_state_bytes + 3}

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
