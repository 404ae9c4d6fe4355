"""C renderer: runtime tables -> ``<model>_tables.c/.h`` and ``iswhm_eval.c/.h`` (C99, no heap, no recursion).

The renderer is a table from operation to C text (:data:`UPWARD`, :data:`DOWNWARD`) plus one small
:class:`CTarget` subclass per numeric target that overrides only the word type, ONE/ZERO, the zero
test, the literal syntax and the mul / add / div snippets (contracts/fixedpoint.md gives their exact
integer semantics; :mod:`iswhm_dsl.targets.base` is the Python twin). Output is deterministic:
the same tables give byte-identical files.

Zero skipping in the generated passes is exact, not an approximation: in every target mul(0, x) = 0
and add(x, 0) = x bit for bit, so a MUL fold stops at a zero accumulator, a node with d = 0 is
skipped, a MUL node with two zero children passes nothing down and with one zero child only that
child gets a term (other_z = pre_z * suf_z, computed by the contract's own folds).
"""
from __future__ import annotations

import re

import numpy as np

from dataclasses import dataclass

from iswhm_dsl import __version__
from iswhm_dsl.ac.circuit import Op
from iswhm_dsl.tables.layout import (
    CIRCUIT_ONLY,
    DERIVED_ARRAYS,
    DOWN_ARRAYS,
    INIT_ARRAYS,
    LOOKUP_ARRAYS,
    LOOKUP_WORDS,
    UP_ARRAYS,
    Tables,
    ctype_for,
    same_word,
)
from iswhm_dsl.tables.schedule import DN_GUARD, UP_MUL_SELECT

FORMAT = "iswhm-tables/2"   # /2: the observe-time lookups (lk_*) and q formats' flag-free dn_dc


# ---- targets: small variants -----------------------------------------------------------------------
# The posterior division (every target but float32) divides by the same f many times a cycle, so it works
# from a reciprocal of f computed once, where f is set (docs/tables.md, "Posterior division"): with the
# divisor normalised to fn = f << z (top bit of the w-bit word set) and v = floor((2^(2w) - 1) / fn) - 2^w,
# the estimate u1 + ((u1 * v) >> w) of floor(U / fn) (u1 = U >> w < fn) is never above the quotient and at
# most 3 below it (1 below when U's low word is 0), so the exact quotient takes a bounded number of
# correction steps on the exactly computed remainder.
DIV_FIELDS = {"fixed": ("uint32_t div_v;", "uint8_t div_z;"), "bfp": ("uint32_t div_v;",), "float": ()}
# (tables.DIV_STATE_BYTES counts these bytes in the RAM figure)


_RECIPROCAL_STEP = """        t = fm - r;
        q <<= 1;
        if (r >= t) {
            r -= t;
            q |= 1u;
        } else {
            r += r + 1u;
        }
"""


def _reciprocal_c(w: int, shift: bool) -> str:
    """``iswhm_div_prepare(fw)``: W.div_z = z (the shift normalising fw, when ``shift``) and W.div_v = v by
    w restoring-division steps of (2^w - 1 - fn) * 2^w + (2^w - 1) by fn (its high word is below fn)."""
    norm = ""
    if shift:
        steps = [s for s in (16, 8, 4, 2, 1) if s < w]
        norm = "".join(f"    if ((fn >> {w - s}u) == 0u) {{\n        fn <<= {s};\n        z += {s}u;\n    }}\n"
                       for s in steps)
    store_z = "    W.div_z = (uint8_t)z;\n" if shift else ""
    zero_z = "        W.div_z = 0u;\n" if shift else ""
    decl_z = ", z = 0u" if shift else ""
    mask = "" if w == 32 else f" & 0x{(1 << w) - 1:x}u"
    return f"""/* once per cycle, where f is set: the reciprocal of the normalised divisor (see iswhm_quot) */
#if defined(__GNUC__)
__attribute__((noinline))                  /* once per cycle: out of iswhm_evaluate's register allocation */
#endif
static void iswhm_div_prepare(uint32_t fw)
{{
    uint32_t fn = fw, fm, r, t, q = 0u, k{decl_z};
    if (fn == 0u) {{
        W.div_v = 0u;
{zero_z}        return;
    }}
{norm}    r = ~fn{mask};                  /* the dividend's high word 2^{w} - 1 - fn < fn; its low word is all ones */
    fm = fn - 1u;
    /* a restoring step on r < fn: 2r + 1 >= fn iff r >= t = fn - 1 - r, then 2r + 1 - fn = r - t (no overflow) */
    for (k = 0u; k < {w // 2}u; ++k) {{     /* two quotient bits a turn */
{_RECIPROCAL_STEP}{_RECIPROCAL_STEP}    }}
    W.div_v = q;
{store_z}}}
"""


def _quot_c(w: int, wide: str, corrections: int) -> str:
    """``iswhm_quot(U, fn)`` = floor(U / fn) for a normalised fn and U < fn * 2^w."""
    return f"""/* floor(U / fn) for fn with its top bit (2^{w - 1}) set and U < fn * 2^{w},
   from W.div_v = floor((2^{2 * w} - 1) / fn) - 2^{w}: the estimate q = u1 + ((u1 * v) >> {w}) is at most {corrections} below the quotient and never above it
   (docs/tables.md), so at most {corrections} correction step(s) on the exact remainder */
static uint32_t iswhm_quot({wide} u, uint32_t fn)
{{
    const uint32_t u1 = (uint32_t)(u >> {w}u);
    uint32_t q = u1 + (uint32_t)((({wide})u1 * W.div_v) >> {w}u), k;
    {wide} r = u - ({wide})q * fn;
    for (k = 0u; k < {corrections}u && r >= fn; ++k) {{
        ++q;
        r -= fn;
    }}
    return q;
}}
"""


class CTarget:
    """What differs between targets in the generated C (base: unsigned fixed point Q(W-F).F)."""

    word = "uint32_t"
    prob = "uint32_t"
    zero_test = "((x) == 0u)"
    below_floor = "(ISWHM_IS_ZERO(f) || (f) < ISWHM_FLOOR_RAW)"
    print_hex = False
    # fan-ins with a straight-line upward kernel: a q word op is a few instructions, so up to 6 (the
    # rover's widest); bfp32's and float32's inlined ops would grow the code by ~3 KB for ~2 % (bfp32)
    unrolled = (2, 3, 4, 5, 6)

    def __init__(self, target):
        self.target = target

    def defines(self) -> str:
        return "#define ISWHM_ONE ((iswhm_word_t)1u << ISWHM_FRAC_BITS)\n#define ISWHM_ZERO ((iswhm_word_t)0u)\n"

    def literal(self, raw) -> str:
        return f"{int(raw)}u"

    def ops(self) -> str:
        """iswhm_mul / iswhm_add and their helpers (emitted before the work buffer)."""
        raise NotImplementedError

    def div_fields(self) -> str:
        """The work buffer's fields of the per-cycle division state (one declaration a line)."""
        return "".join(f"    {x}\n" for x in DIV_FIELDS[self.target.kind])

    def div_prepare(self, f: str = "(uint32_t)W.f") -> str:
        """The line run where f is set (iswhm_evaluate): the per-cycle division state, or ''."""
        if not DIV_FIELDS[self.target.kind]:
            return ""
        return f"    iswhm_div_prepare({f});              /* reciprocal of f for the posteriors */\n"

    def div_ops(self) -> str:
        """iswhm_div (and its per-cycle preparation), emitted after the work buffer it reads."""
        raise NotImplementedError

    def describe(self) -> str:
        t = self.target
        return f"unsigned Q{t.word_bits - t.frac_bits}.{t.frac_bits} in {self.word}"


class Q15(CTarget):
    word = "uint16_t"
    prob = "uint16_t"
    wide = "uint32_t"

    def ops(self) -> str:
        F = self.target.frac_bits
        return f"""#define ISWHM_FRAC_BITS {F}u
static iswhm_word_t iswhm_mul(iswhm_word_t a, iswhm_word_t b)
{{
    return (iswhm_word_t)(((({self.wide})a * b) + (({self.wide})1u << {F - 1}u)) >> {F}u);
}}

static iswhm_word_t iswhm_add(iswhm_word_t a, iswhm_word_t b)
{{
    return (iswhm_word_t)(a + b);
}}
"""

    def div_ops(self) -> str:
        w, F = self.target.word_bits, self.target.frac_bits
        return _reciprocal_c(w, True) + "\n" + _quot_c(w, self.wide, 3) + f"""
/* min(((d << F) + (f >> 1)) / f, ONE); f must be W.f (the reciprocal is of W.f). d >= f gives at least ONE;
   otherwise the quotient is floor(U / fn) with fn = f << z, U = (d << (F + z)) + ((f >> 1) << z) < fn * 2^{w} */
static iswhm_prob_t iswhm_div(iswhm_word_t d, iswhm_word_t f)
{{
    const uint32_t z = W.div_z, fw = f, dw = d;
    uint32_t q;
    if (fw == 0u) {{
        return 0u;
    }}
    if (dw >= fw) {{
        return (iswhm_prob_t)ISWHM_ONE;
    }}
    q = iswhm_quot((({self.wide})dw << ({F}u + z)) + ((fw >> 1) << z), fw << z);
    return (iswhm_prob_t)(q > (uint32_t)ISWHM_ONE ? (uint32_t)ISWHM_ONE : q);
}}
"""


class Q31(Q15):
    word = "uint32_t"
    prob = "uint32_t"
    wide = "uint64_t"


class Float32(CTarget):
    word = "float"
    prob = "float"
    zero_test = "((x) == 0.0f)"
    below_floor = "(ISWHM_IS_ZERO(f))"
    unrolled = (2, 3, 4)

    def describe(self) -> str:
        return "IEEE binary32 float, round to nearest even, no FMA contraction (-ffp-contract=off)"

    def defines(self) -> str:
        return "#define ISWHM_ONE 1.0f\n#define ISWHM_ZERO 0.0f\n"

    def literal(self, raw) -> str:
        return float(np.float32(raw)).hex() + "f"

    def ops(self) -> str:
        return """static iswhm_word_t iswhm_mul(iswhm_word_t a, iswhm_word_t b)
{
    return a * b;
}

static iswhm_word_t iswhm_add(iswhm_word_t a, iswhm_word_t b)
{
    return a + b;
}
"""

    def div_ops(self) -> str:
        return """static iswhm_prob_t iswhm_div(iswhm_word_t d, iswhm_word_t f)
{
    return f == 0.0f ? 0.0f : d / f;
}
"""


class Bfp32(CTarget):
    word = "iswhm_word_t"             # a struct, typedef'd in the header
    prob = "uint32_t"
    zero_test = "((x).m == 0u)"
    below_floor = "(ISWHM_IS_ZERO(f))"
    unrolled = (2, 3, 4)

    def describe(self) -> str:
        return "bfp32: {uint32 m; int32 e}, value m * 2^e, m == 0 or m >= 2^31; posteriors Q1.31"

    def defines(self) -> str:
        return "#define ISWHM_ONE iswhm_one\n#define ISWHM_ZERO iswhm_zero\n"

    def literal(self, raw) -> str:
        return f"{{0x{int(raw[0]):08x}u, {int(raw[1])}}}"

    def ops(self) -> str:
        # 32-bit forms of the contract's 64-bit mul and add (equal on normalised operands; the proof is in
        # docs/tables.md and tests/test_c_arith.py checks them against the Python twin). always_inline under
        # GNU C: called, the 8-byte struct would be returned through memory (AAPCS).
        return """#if defined(__GNUC__)
#define ISWHM_WORD_OP static inline __attribute__((always_inline))
#else
#define ISWHM_WORD_OP static
#endif
static const iswhm_word_t iswhm_one = {0x80000000u, -31};
static const iswhm_word_t iswhm_zero = {0u, 0};

/* p = ma * mb >= 2^62 for nonzero (normalised) mantissas, so hi == 0 iff an operand is 0; keep bits
   63..32 (bit 63 set) or 62..31, round half up on the next bit; only the second case can carry out
   (bits 62..31 all ones), to m = 2^31 one exponent up */
ISWHM_WORD_OP iswhm_word_t iswhm_mul(iswhm_word_t a, iswhm_word_t b)
{
    iswhm_word_t r;
    const uint64_t p = (uint64_t)a.m * b.m;
    uint32_t hi = (uint32_t)(p >> 32), lo = (uint32_t)p;
    if (hi == 0u) {
        return iswhm_zero;
    }
    r.e = a.e + b.e + 32;
    if (hi < 0x80000000u) {
        hi = (hi << 1) | (lo >> 31);
        lo <<= 1;
        r.e -= 1;
    }
    r.m = hi + (lo >> 31);
    if (r.m == 0u) {
        r.m = 0x80000000u;
        r.e += 1;
    }
    return r;
}

/* a >= b (by exponent), d = ea - eb: the contract's 64-bit sum rounded to 32 bits is ma + (mb >> d) plus
   the rounding bit t = bit d-1 of mb (d = 32: t = 1; d > 32: the result is a); a carry out of 32 bits
   drops one more bit, whose value is then the rounding bit */
ISWHM_WORD_OP iswhm_word_t iswhm_add(iswhm_word_t a, iswhm_word_t b)
{
    iswhm_word_t r;
    uint32_t d, h, t, s;
    if (a.m == 0u) {
        return b;
    }
    if (b.m == 0u) {
        return a;
    }
    if (a.e < b.e) {
        r = a;
        a = b;
        b = r;
    }
    d = (uint32_t)a.e - (uint32_t)b.e;
    if (d > 32u) {
        return a;
    }
    if (d == 0u) {
        h = b.m;
        t = 0u;
    } else {
        t = b.m >> (d - 1u);
        h = t >> 1;
        t &= 1u;
    }
    s = a.m + h;
    r.e = a.e;
    if (s < h) {
        t = s & 1u;
        s = (s >> 1) | 0x80000000u;
        r.e += 1;
    }
    r.m = s + t;
    if (r.m == 0u) {
        r.m = 0x80000000u;
        r.e += 1;
    }
    return r;
}
"""

    def div_prepare(self, f: str = "W.f.m") -> str:
        return super().div_prepare(f)

    def div_ops(self) -> str:
        return _reciprocal_c(32, False) + "\n" + _quot_c(32, "uint64_t", 1) + """
/* Q1.31 posterior: q = floor((md << 32) / mf) is in [2^31, 2^33), so s = ed - ef - 1 >= 0 always clamps to
   2^31 and a shift by sh = -s > 33 always rounds to 0; otherwise q / 2^sh rounded half up, clamped to 2^31.
   q = 2^32 + floor(((md - mf) << 32) / mf) when md >= mf. f must be W.f (the reciprocal is of W.f.m). */
static iswhm_prob_t iswhm_div(iswhm_word_t d, iswhm_word_t f)
{
    uint64_t q;
    uint32_t top, sh;
    int32_t s;
    if (f.m == 0u || d.m == 0u) {
        return 0u;
    }
    s = d.e - f.e - 1;
    if (s >= 0) {
        return 0x80000000u;
    }
    if (s < -33) {
        return 0u;
    }
    sh = (uint32_t)-s;
    top = d.m >= f.m ? 1u : 0u;
    q = ((uint64_t)top << 32) | iswhm_quot((uint64_t)(top != 0u ? d.m - f.m : d.m) << 32, f.m);
    q = (q + ((uint64_t)1u << (sh - 1u))) >> sh;
    return q > 0x80000000u ? 0x80000000u : (uint32_t)q;
}
"""


def c_target(target) -> CTarget:
    """The C variant of a runtime target (q15 / q31 with any F, float32, bfp32)."""
    if target.kind == "fixed":
        return (Q15 if target.word_bits == 16 else Q31)(target)
    return Float32(target) if target.kind == "float" else Bfp32(target)


# ---- the op table ------------------------------------------------------------------------------------
# Leaves need no case: parameters are copied into v[] once by iswhm_init and indicators are written into
# v[] by iswhm_observe / iswhm_unobserve (the tables put both before the inner nodes), so the passes only
# visit inner nodes; d[] of a parameter is never needed, so no term is accumulated into one (c < P).
# The upward pass walks runs of equal kernels (Tables.up_schedule: nodes by level, then op and fan-in);
# every node is its own left fold, so the order of nodes does not change a bit of v[]. Per op: the C
# function of the fold, and the fan-ins that get a straight-line kernel (others: the generic loop).
UPWARD = {Op.ADD: "iswhm_add", Op.MUL: "iswhm_mul"}


def _indent(text: str, n: int) -> str:
    pad = " " * n
    return "\n".join(pad + line if line else line for line in text.split("\n"))


def _fold(fn: str, k: int, first: int = 0) -> str:
    acc = f"W.v[cp[{first}]]"
    for j in range(first + 1, k):
        acc = f"{fn}({acc}, W.v[cp[{j}]])"
    return acc


def _run_cases(fn: str, stop: str, unrolled: tuple[int, ...], first: int = 0, guard: str = "") -> str:
    """One kernel's branches over the fan-in: straight-line folds of cp[first..k-1] for the unrolled
    fan-ins, then the generic loop (``stop``: its extra loop condition); ``guard`` prefixes the fold."""
    cases = [f"if (k == {k}u) {{\n    for (; n != 0u; --n, cp += {k}) {{\n"
             f"        *vo++ = {guard}{_fold(fn, k, first)};\n    }}\n}}" for k in unrolled]
    cases.append("{\n    for (; n != 0u; --n, cp += k) {\n"
                 f"        acc = {guard}W.v[cp[{first}]];\n"
                 f"        for (j = {first + 1}u; j < k{stop}; ++j) {{\n            acc = {fn}(acc, W.v[cp[j]]);\n        }}\n"
                 "        *vo++ = acc;\n    }\n}")
    return " else ".join(cases)


def _upward_kernels(indent: int, unrolled: tuple[int, ...]) -> str:
    """The body of the run loop: one branch per (kernel, unrolled fan-in), then the generic left fold
    (a MUL fold stops at a zero accumulator: mul(0, x) = 0 exactly, as in the straight-line kernels).
    The select kernel (a MUL with an indicator child, read first) is ZERO when the indicator is and
    otherwise the fold of the other children: the indicator is ONE or ZERO and mul(ONE, x) = x exactly,
    so this is the node's left fold bit for bit, one multiplication fewer."""
    zero_stop = " && !ISWHM_IS_ZERO(acc)"
    parts = [f"if (op == {int(op)}u) {{ /* {op.name} */\n"
             f"{_indent(_run_cases(fn, zero_stop if op == Op.MUL else '', unrolled), 4)}\n}}" for op, fn in UPWARD.items()]
    select = _run_cases(UPWARD[Op.MUL], zero_stop, unrolled, first=1, guard="ISWHM_IS_ZERO(W.v[cp[0]]) ? ISWHM_ZERO : ")
    parts.append(f"if (op == {UP_MUL_SELECT}u) {{ /* MUL with an indicator child (cp[0]) */\n{_indent(select, 4)}\n}}")
    return _indent(" else ".join(parts), indent)


# The downward pass walks runs of the pruned schedule (Tables.down_schedule, root first) with one kernel
# per (op, fan-in), like the upward pass: per run its code (ADD: terms per node, | 1 << 6 when guarded; MUL:
# fan-in | 1 << 7 | mask << 8) and node count; per node its d slot (dn_self); the per-edge arrays are
# consumed in order, vp over dn_vc (per MUL node its guard's v slot, then the v slots of its children) and
# dp over dn_dc (one entry per term: the child's d slot << 1 | first). All of it describes each node's
# downward view (Tables.down_kids): a MUL node with an indicator child lambda that needs no derivative is
# run as the node without lambda -- bit for bit the contract's terms when v[lambda] is ONE (the proof is
# at Tables.down_lambda); a reduced node of one child passes d itself, like an ADD node (the guarded ADD
# kernel). Every MUL node and every guarded ADD node first tests its guard (Tables.down_guard: lambda, or
# a nonzero parameter when there is none): when it is ZERO every term is ZERO and the node is skipped.
# Only the children with a term (bit set in the MUL mask mk, or listed for an ADD) get one; no parameter
# ever does. Each kernel is the body of one node, run with di != 0 (a node whose d is ZERO passes only ZERO
# terms: skipped) and its guard not ZERO, its entries at ep and its children's v slots at vp (the guard at
# vp[-1]).
def _term(mask: int, value: str) -> str:
    return f"if ((mk & {mask}u) != 0u) {{\n    e = *ep++;\n    t = {value};\n    ISWHM_PUT(e, t);\n}}"


def _loads(k: int) -> str:
    """A MUL kernel's loads of its view's k children: x0 = W.v[vp[0]]; ..."""
    return "".join(f"x{j} = W.v[vp[{j}]];\n" for j in range(k))


# A zero child needs no special path: other_j is formed by the contract's own folds whatever the values, a
# zero factor makes it ZERO exactly (mul(x, 0) = mul(0, x) = 0 in every target) and a ZERO term leaves its
# d slot as it was (add(d, 0) = d; a first term stores ZERO into a slot that holds ZERO).
_MUL3 = ("/* suf_0 = v1*v2, other_1 = pre_1*suf_1 = v0*v2, pre_2 = v0*v1 */\n" + _loads(3)
         + _term(1, "iswhm_mul(di, iswhm_mul(x1, x2))") + "\n" + _term(2, "iswhm_mul(di, iswhm_mul(x0, x2))")
         + "\n" + _term(4, "iswhm_mul(di, iswhm_mul(x0, x1))"))
_MUL4 = ("/* pre_2 = v0*v1, pre_3 = pre_2*v2, suf_1 = v2*v3, suf_0 = v1*suf_1; other_1 = v0*suf_1, other_2 = pre_2*v3\n"
         "   (suf_1 only when child 0 or 1 needs a term, pre_2 only when child 2 or 3 does) */\n" + _loads(4) +
         "if ((mk & 3u) != 0u) {\n    q = iswhm_mul(x2, x3);\n"
         + _indent(_term(1, "iswhm_mul(di, iswhm_mul(x1, q))") + "\n" + _term(2, "iswhm_mul(di, iswhm_mul(x0, q))"), 4)
         + "\n}\nif ((mk & 12u) != 0u) {\n    p = iswhm_mul(x0, x1);\n"
         + _indent(_term(4, "iswhm_mul(di, iswhm_mul(p, x3))") + "\n" + _term(8, "iswhm_mul(di, iswhm_mul(p, x2))"), 4)
         + "\n}")

_MUL5 = ("/* suf_2 = v3*v4, suf_1 = v2*suf_2, suf_0 = v1*suf_1; pre_2 = v0*v1, pre_3 = pre_2*v2, pre_4 = pre_3*v3;\n"
         "   other_1 = v0*suf_1, other_2 = pre_2*suf_2, other_3 = pre_3*v4 (suffixes only down to the first child\n"
         "   with a term, prefixes only up to the last) */\n" + _loads(5) +
         "q = ISWHM_ZERO;                    /* set below whenever child 0, 1 or 2 has a term (the only readers) */\n"
         "if ((mk & 7u) != 0u) {\n    q = iswhm_mul(x3, x4);\n    if ((mk & 3u) != 0u) {\n        r = iswhm_mul(x2, q);\n"
         + _indent(_term(1, "iswhm_mul(di, iswhm_mul(x1, r))") + "\n" + _term(2, "iswhm_mul(di, iswhm_mul(x0, r))"), 8)
         + "\n    }\n}\nif ((mk & 28u) != 0u) {\n    p = iswhm_mul(x0, x1);\n"
         + _indent(_term(4, "iswhm_mul(di, iswhm_mul(p, q))"), 4)
         + "\n    if ((mk & 24u) != 0u) {\n        p = iswhm_mul(p, x2);\n"
         + _indent(_term(8, "iswhm_mul(di, iswhm_mul(p, x4))") + "\n" + _term(16, "iswhm_mul(di, iswhm_mul(p, x3))"), 8)
         + "\n    }\n}")

_MULJ = ("/* one child j gets a term: other_j = pre_j * suf_j by the contract's folds, no shortcut needed (a zero\n"
         "   child makes it ZERO exactly); q starts as suf_j (read but unused when j = n - 1) */\n"
         "q = W.v[vp[n - 1u]];\nfor (i = n - 1u; i-- > j + 1u;) {\n    q = iswhm_mul(W.v[vp[i]], q);\n}\n"
         "if (j >= 1u) {\n    p = W.v[vp[0]];\n    for (i = 1u; i < j; ++i) {\n        p = iswhm_mul(p, W.v[vp[i]]);\n    }\n"
         "    q = j + 1u < n ? iswhm_mul(p, q) : p;\n}\n"
         "t = iswhm_mul(di, q);\ne = ep[0];\nISWHM_PUT(e, t);")


@dataclass(frozen=True)
class DownKernel:
    """One downward kernel: run over the nodes of a run whose (op, fan-in, mask) selects it."""

    when: str | None                 # C condition on the run (n = code & 0x3f, mk = code >> 8); None: the rest
    params: str                      # what the run passes: "n", "mk" or "n, mk"
    step: str | None                 # how far vp moves per node, the guard included (None: ADD, no values read)
    ints: str                        # integer locals besides s
    words: str                       # word locals besides di
    body: str                        # one node with di != 0: its entries at ep, its children's v slots at vp
    setup: str = ""                  # once per run


_ADD_BODY = "for (j = 0u; j < n; ++j) {\n    e = ep[j];\n    ISWHM_PUT(e, di);\n}"
DOWNWARD = {   # in dispatch order: a run takes the first kernel whose condition holds
    "gadd": DownKernel(f"(code & {DN_GUARD}u) != 0u", "n", "1u", "j, e", "", _ADD_BODY),
    "add2": DownKernel("code == 2u", "n", None, "e", "", "e = ep[0];\nISWHM_PUT(e, di);\ne = ep[1];\nISWHM_PUT(e, di);"),
    "add3": DownKernel("code == 3u", "n", None, "e", "", "e = ep[0];\nISWHM_PUT(e, di);\ne = ep[1];\nISWHM_PUT(e, di);\n"
                       "e = ep[2];\nISWHM_PUT(e, di);"),
    "add": DownKernel("(code & 0x80u) == 0u", "n", None, "j, e", "", _ADD_BODY),
    "mul2": DownKernel("n == 2u", "mk", "3u", "e", "x0, x1, t",
                       "/* other_0 = v[c1], other_1 = v[c0] */\n" + _loads(2)
                       + _term(1, "iswhm_mul(di, x1)") + "\n" + _term(2, "iswhm_mul(di, x0)")),
    "mul3": DownKernel("n == 3u", "mk", "4u", "e", "x0, x1, x2, t", _MUL3),
    "mul4": DownKernel("n == 4u", "mk", "5u", "e", "x0, x1, x2, x3, p, q, t", _MUL4),
    "mul5": DownKernel("n == 5u && (mk & (mk - 1u)) != 0u", "mk", "6u", "e", "x0, x1, x2, x3, x4, p, q, r, t", _MUL5),
    "mulj": DownKernel("(mk & (mk - 1u)) == 0u", "n, mk", "n + 1u", "i, j, e", "p, q, t", _MULJ,
                       "for (j = 0u; j + 1u < n && ((mk >> j) & 1u) == 0u; ++j) {   /* the one child with a term */\n}\n"),
    "mul": DownKernel(None, "n, mk", "n + 1u", "", "", "iswhm_mul_down(vp, ep, n, di, mk);"),
}


def _downward_kernel(name: str, t: Tables) -> str:
    """One run function: the kernel's body for each of the run's cnt nodes whose d is not ZERO and (a
    kernel that reads values) whose guard v[vp[-1]] is not ZERO; every node moves dp past its terms and vp
    past its guard and children (dn_vc ends in one unread entry, so vp, one past a guard, stays within the
    array), and clears its d slot when it is not ZERO (see ISWHM_PUT)."""
    k = DOWNWARD[name]
    sl, vc, dc = ctype_for(t.dn_self), ctype_for(t.dn_vc), ctype_for(t.dn_dc)
    params = ", ".join(f"uint32_t {x.strip()}" for x in k.params.split(","))
    terms = "iswhm_bits(mk)" if "mk" in k.params else "n"
    ints = ", ".join(["s"] + ([k.ints] if k.ints else []))
    words = ", ".join(["di"] + ([k.words] if k.words else []))
    body = _indent("ep = dp;\n" + k.body, 12)
    vdecl = vsave = values = ""
    if k.step is not None:
        body = (f"            if (!ISWHM_IS_ZERO(W.v[vp[-1]])) {{     /* the guard: ZERO makes every term ZERO */\n"
                f"{_indent(body, 4)}\n            }}")
        vdecl = f"    const {vc} *vp = cur->vp + 1;             /* past the first node's guard */\n"
        vsave = "    cur->vp = vp - 1;\n"
        values = f"\n        vp += {k.step};"
    return f"""static void iswhm_down_{name}(iswhm_cursor_t *cur, uint32_t cnt, {params})
{{
    const {sl} *sp = cur->sp;
{vdecl}    const {dc} *dp = cur->dp;
    const {dc} *ep;
    const uint32_t nt = {terms};
    uint32_t {ints};
    iswhm_word_t {words};
{_indent(k.setup, 4)}    for (; cnt != 0u; --cnt) {{
        s = *sp++;
        di = W.d[s];
        if (!ISWHM_IS_ZERO(di)) {{
            W.d[s] = ISWHM_ZERO;           /* the slot is free from here: keep it ZERO */
{body}
        }}
        dp += nt;{values}
    }}
    cur->sp = sp;
{vsave}    cur->dp = dp;
}}
"""


def _fill4(array: str, lo: str, hi: str, count: int, value: str, what: str) -> str:
    """C statements storing ``value`` into array[lo .. hi-1] (``count`` words): four stores per loop turn,
    then the count % 4 left over as straight-line stores (no tail loop to analyse)."""
    lines = [f"    for (k = {lo}; k + 4u <= {hi}; k += 4u) {{   /* {what}, four stores per turn */"]
    lines += [f"        {array}[k{f' + {j}u' if j else ''}] = {value};" for j in range(4)] + ["    }"]
    lines += [f"    {array}[{hi} - {j}u] = {value};" for j in range(count % 4, 0, -1)]
    return "\n".join(lines)


def _param_copy(t: Tables) -> str:
    """iswhm_init's copy of the parameters into v[] (none when the circuit has no parameter: a loop
    `k < 0u` would not pass -Wtype-limits)."""
    if not t.param:
        return "    /* the circuit has no parameter */\n"
    return (f"    uint32_t k;\n    for (k = 0u; k < ISWHM_P; ++k) {{\n        W.v[k] = {t.model}_param[k];\n"
            "    }\n")


def _one_slot_init(t: Tables) -> str:
    """iswhm_init's store of ONE into the extra v slot that guards the MUL views when no parameter is
    nonzero (Tables.one_slot; none otherwise)."""
    if t.one_slot is None:
        return ""
    return f"    W.v[{t.one_slot}u] = ISWHM_ONE;              /* never ZERO: the downward guard of the MUL views */\n"


def _observe_clamps(t: Tables) -> str:
    """iswhm_unobserve_all's loop over the clamped variables (none: no loop, whose test would be 0 < 0)."""
    if not t.clamped:
        return ""
    m, M = t.model, t.model.upper()
    return (f"    for (k = 0u; k < {M}_N_CLAMPED; ++k) {{   /* the flight-rule clamps */\n"
            f"        (void)iswhm_observe({m}_clamped[k], (uint32_t){m}_clamp[{m}_clamped[k]]);\n    }}\n")


def _lookups_none(t: Tables) -> str:
    """iswhm_unobserve_all's copy of every lookup's unobserved word (none: no loop, whose test would be 0 < 0)."""
    if not t.lk_slot:
        return ""
    return (f"    for (k = 0u; k < {len(t.lk_slot)}u; ++k) {{   /* every lookup unobserved */\n"
            f"        W.v[{t.model}_lk_slot[k]] = {t.model}_lk_none[k];\n    }}\n")


def _put_macro(t: Tables) -> str:
    """ISWHM_PUT(e, t): one term t for the child whose dn_dc entry is e (bfp32, float32: d slot << 1 |
    first; q formats: the d slot). The slot is ZERO until its first term, so adding is always exact; where
    add is a call (bfp32, float32) the first term is stored instead (add(ZERO, t) = t bit for bit), where
    it is one instruction (q formats) the test would cost more than it saves, and the entry has no flag."""
    if t.exact_add:
        return "#define ISWHM_PUT(e, t) (W.d[(e)] = iswhm_add(W.d[(e)], (t)))\n"
    return ("#define ISWHM_PUT(e, t) \\\n    do { \\\n        if (((e) & 1u) != 0u) { \\\n"
            "            W.d[(e) >> 1] = (t); \\\n        } else { \\\n"
            "            W.d[(e) >> 1] = iswhm_add(W.d[(e) >> 1], (t)); \\\n        } \\\n    } while (0)\n")


def _downward_dispatch(indent: int) -> str:
    """Per run: the first kernel whose condition holds."""
    calls = [(k.when, f"iswhm_down_{name}(&cur, cnt, {k.params});") for name, k in DOWNWARD.items()]
    text = " else ".join(f"if ({when}) {{\n    {call}\n}}" if when else f"{{\n    {call}\n}}" for when, call in calls)
    return _indent(text, indent)


# ---- files -------------------------------------------------------------------------------------------
def banner(name: str, meta: dict) -> str:
    """The header comment of every generated file (first line is machine-readable)."""
    lines = [f"/* {name}: {FORMAT} model={meta['model']} target={meta['target']}",
             f" * generated by iswhm {__version__}; do not edit (iswhm verify --tables checks it).",
             f" * spec sha256 {meta.get('spec_sha256', '-')}",
             f" * circuit sha256 {meta.get('circuit_sha256', '-')}", " */"]
    return "\n".join(lines) + "\n"


def _array(ctype: str, name: str, values: list[str], per_line: int = 12) -> str:
    rows = [", ".join(values[k:k + per_line]) for k in range(0, len(values), per_line)] or ["0"]
    body = ",\n".join("    " + r for r in rows)
    return f"const {ctype} {name}[{max(len(values), 1)}] = {{\n{body}\n}};\n"


CIRCUIT_ONLY_NOTE = """/* The canonical circuit: `iswhm verify --tables` rebuilds the circuit from these rows and re-derives
   every schedule below from them, refusing a file where one row differs. The evaluator reads only the
   schedules, so the canonical rows are compiled only on request (-DISWHM_CIRCUIT_TABLES, e.g. for an
   on-board self-check) and take no flash otherwise. */"""


def render_tables_c(t: Tables, meta: dict) -> str:
    m = t.model
    ct = c_target(t.target)
    out = [banner(f"{m}_tables.c", meta), f'#include "{m}_tables.h"\n', CIRCUIT_ONLY_NOTE, "#if defined(ISWHM_CIRCUIT_TABLES)"]
    for name in CIRCUIT_ONLY:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append("#endif /* ISWHM_CIRCUIT_TABLES */\n")
    out.append(_array("iswhm_word_t", f"{m}_param", [ct.literal(x) for x in t.param], 6 if t.target.kind != "fixed" else 10))
    for name in ("var_slot", "clamp", "health") + INIT_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append(f"/* downward schedule: derivatives={t.derivatives} ({len(t.down)} of "
               f"{sum(1 for o in t.op if o >= int(Op.ADD))} inner nodes, {len(t.dn_dc)} terms, d[{t.n_d}]) */\n")
    for name in DOWN_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append(f"/* upward schedule: {len(t.up_run_n)} runs of (op, fan-in) over the inner nodes by level, "
               f"v[{t.n_v}] */\n")
    for name in UP_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    out.append(f"/* observe-time lookups: {len(t.lk_slot)} nodes whose value depends on one variable's evidence, "
               f"{len(t.lk_val)} words by (variable, observed state) and {len(t.lk_none)} unobserved */\n")
    for name in LOOKUP_ARRAYS:
        vals = getattr(t, name)
        out.append(_array(ctype_for(vals), f"{m}_{name}", [str(x) for x in vals], 20))
    for name in LOOKUP_WORDS:
        out.append(_array("iswhm_word_t", f"{m}_{name}", [ct.literal(x) for x in getattr(t, name)],
                          6 if t.target.kind != "fixed" else 10))
    out.append(f"const uint32_t {m}_floor_raw = {int(t.floor_raw)}u;\n")
    return "\n".join(out)


def render_tables_h(t: Tables, meta: dict) -> str:
    m, M = t.model, t.model.upper()
    lines = [banner(f"{m}_tables.h", meta), f"#ifndef {M}_TABLES_H", f"#define {M}_TABLES_H", "",
             '#include "iswhm_eval.h"', "",
             f"#define {M}_N_NODES {t.n_nodes}u", f"#define {M}_N_EDGES {len(t.child)}u",
             f"#define {M}_N_PARAMS {len(t.param)}u", f"#define {M}_N_VARS {t.n_vars}u",
             f"#define {M}_N_SLOTS {t.n_slots}u", f"#define {M}_N_HEALTH {len(t.health)}u",
             f"#define {M}_N_HEALTH_STATES {t.n_health_states}u",
             f"#define {M}_MAX_FANIN {t.max_fanin}u", f"#define {M}_ROOT {t.root}u",
             f"#define {M}_N_DOWN {len(t.down)}u", f"#define {M}_N_UP_RUNS {len(t.up_run_n)}u",
             f"#define {M}_N_DN_RUNS {len(t.dn_run_n)}u", f"#define {M}_N_CLAMPED {len(t.clamped)}u",
             f"#define {M}_N_V {t.n_v}u", f"#define {M}_N_D {t.n_d}u",
             f"#define {M}_ROOT_V {t.root_v}u", f"#define {M}_ROOT_D {t.root_d}u", "",
             "/* variables (index: name = state indices) */"]
    for v, name in enumerate(t.var_names):
        states = ", ".join(f"{k} {s}" for k, s in enumerate(t.var_states[v]))
        lines.append(f"/* {v}: {_comment_safe(name)} = {_comment_safe(states)} */")
    lines += ["", "#if defined(ISWHM_CIRCUIT_TABLES)   /* the canonical circuit (see the tables file) */"]
    for name in CIRCUIT_ONLY:
        vals = getattr(t, name)
        lines.append(f"extern const {ctype_for(vals)} {m}_{name}[{max(len(vals), 1)}];")
    lines.append("#endif")
    lines.append(f"extern const iswhm_word_t {m}_param[{max(len(t.param), 1)}];")
    for name in ("var_slot", "clamp", "health") + INIT_ARRAYS + DOWN_ARRAYS + UP_ARRAYS + LOOKUP_ARRAYS:
        vals = getattr(t, name)
        lines.append(f"extern const {ctype_for(vals)} {m}_{name}[{max(len(vals), 1)}];")
    for name in LOOKUP_WORDS:
        lines.append(f"extern const iswhm_word_t {m}_{name}[{max(len(getattr(t, name)), 1)}];")
    lines += [f"extern const uint32_t {m}_floor_raw;", "", f"#endif /* {M}_TABLES_H */", ""]
    return "\n".join(lines)


def _comment_safe(text: str) -> str:
    return text.replace("*/", "* /").replace("/*", "/ *")


def render_eval_h(t: Tables, meta: dict) -> str:
    ct = c_target(t.target)
    word = ("typedef struct {\n    uint32_t m; /* 0 or in [2^31, 2^32) */\n    int32_t e;\n} iswhm_word_t;"
            if t.target.kind == "bfp" else f"typedef {ct.word} iswhm_word_t;")
    return f"""{banner("iswhm_eval.h", meta)}#ifndef ISWHM_EVAL_H
#define ISWHM_EVAL_H

#include <stdint.h>

/* target {t.target.name}: {ct.describe()} */
#define ISWHM_TARGET "{t.target.name}"
{word}
typedef {ct.prob} iswhm_prob_t;   /* posteriors ({'Q1.31' if t.target.kind == 'bfp' else 'the word format'}) */

void iswhm_init(void);
int iswhm_observe(uint32_t var, uint32_t state);       /* 0, or -1 for a bad index */
int iswhm_unobserve(uint32_t var);
void iswhm_unobserve_all(void);                        /* re-applies the flight-rule clamps */
iswhm_word_t iswhm_evaluate(void);                     /* upward pass; returns P(e) (at once if nothing changed) */
void iswhm_differentiate(void);                        /* downward pass (at once if nothing changed) */
iswhm_prob_t iswhm_posterior(uint32_t var, uint32_t state);
uint32_t iswhm_health_posteriors(iswhm_prob_t *out);  /* every health posterior (<MODEL>_N_HEALTH_STATES) */
iswhm_word_t iswhm_retracted(uint32_t var, uint32_t state);  /* P(x, e - X) */
iswhm_word_t iswhm_evidence_probability(void);
int iswhm_below_floor(void);                           /* P(e) below the certified floor (or 0) */
uint32_t iswhm_health_count(void);
uint32_t iswhm_health_var(uint32_t k);                 /* variable index of health output k */
uint32_t iswhm_state_count(uint32_t var);

#endif /* ISWHM_EVAL_H */
"""


def render_eval_c(t: Tables, meta: dict) -> str:
    ct = c_target(t.target)
    m, M = t.model, t.model.upper()
    obs_type = ctype_for([-1, max((t.var_slot[v + 1] - t.var_slot[v] for v in range(t.n_vars)), default=1)])
    vc_type, dc_type, sl_type, mask_bits = ctype_for(t.dn_vc), ctype_for(t.dn_dc), ctype_for(t.dn_self), t.max_fanin
    kernels = "\n".join(_downward_kernel(name, t) for name in DOWNWARD)
    return f"""{banner("iswhm_eval.c", meta)}#include "iswhm_eval.h"
#include "{m}_tables.h"

/* ---- target {t.target.name}: word operations (contracts/fixedpoint.md) ---- */
{ct.defines()}#define ISWHM_IS_ZERO(x) {ct.zero_test}
#define ISWHM_FLOOR_RAW {m}_floor_raw
#define ISWHM_P {M}_N_PARAMS                      /* nodes 0 .. P-1: parameters */
#define ISWHM_L ({M}_N_PARAMS + {M}_N_SLOTS)       /* nodes P .. L-1: indicators by slot; L ..: inner */
{ct.ops()}
/* ---- the one static work buffer, sized from the tables ----
   v: parameters, indicators, then inner values in slots shared by liveness; d: slot 0 is never written
   (reads as ZERO: unserved indicators), the others shared by liveness (docs/tables.md, work buffer) */
static struct {{
    iswhm_word_t v[{M}_N_V];
    iswhm_word_t d[{M}_N_D];
    iswhm_word_t pre[{M}_MAX_FANIN];
    iswhm_word_t suf[{M}_MAX_FANIN];
    iswhm_word_t f;
{ct.div_fields()}    {obs_type} observed[{M}_N_VARS];
    uint8_t below_floor;
    uint8_t have_v;
    uint8_t have_d;
}} W;

/* ---- target {t.target.name}: posterior division (after the work buffer: it reads the per-cycle state) ---- */
{ct.div_ops()}
/* The nodes whose value is a function of one variable's evidence alone (Tables.lookups) are not computed
   by the upward pass: their words, tabulated in the target's arithmetic per observed state of the variable
   (lk_val) and for "unobserved" (lk_none), are copied into v[] when the variable's evidence changes. */
static void iswhm_lookup(uint32_t var, uint32_t state)
{{
    uint32_t k = (uint32_t){m}_lk_ofs[var];
    const uint32_t e = (uint32_t){m}_lk_ofs[var + 1u];
    const iswhm_word_t *src = &{m}_lk_val[(uint32_t){m}_lk_vofs[var] + state * (e - k)];
    for (; k < e; ++k) {{
        W.v[{m}_lk_slot[k]] = *src++;
    }}
}}

static void iswhm_lookup_none(uint32_t var)
{{
    uint32_t k;
    for (k = (uint32_t){m}_lk_ofs[var]; k < (uint32_t){m}_lk_ofs[var + 1u]; ++k) {{
        W.v[{m}_lk_slot[k]] = {m}_lk_none[k];
    }}
}}

void iswhm_unobserve_all(void)
{{
    uint32_t k;
{_fill4("W.v", "ISWHM_P", "ISWHM_L", t.n_slots, "ISWHM_ONE", "every indicator ONE")}
{_fill4("W.observed", "0u", M + "_N_VARS", t.n_vars, "-1", "nothing observed")}
{_lookups_none(t)}{_observe_clamps(t)}    W.have_v = 0u;
    W.have_d = 0u;
}}

void iswhm_init(void)
{{
{_param_copy(t)}    W.d[0] = ISWHM_ZERO;
{_one_slot_init(t)}    iswhm_unobserve_all();
}}

int iswhm_observe(uint32_t var, uint32_t state)
{{
    uint32_t s, a, b;
    if (var >= {M}_N_VARS) {{
        return -1;
    }}
    a = {m}_var_slot[var];
    b = {m}_var_slot[var + 1u];
    if (state >= b - a) {{
        return -1;
    }}
    if (W.observed[var] == ({obs_type})state) {{
        return 0;                          /* unchanged: v, d and the posteriors stay valid */
    }}
    for (s = a; s < b; ++s) {{
        W.v[ISWHM_P + s] = s - a == state ? ISWHM_ONE : ISWHM_ZERO;
    }}
    iswhm_lookup(var, state);
    W.observed[var] = ({obs_type})state;
    W.have_v = 0u;
    W.have_d = 0u;
    return 0;
}}

int iswhm_unobserve(uint32_t var)
{{
    uint32_t s;
    if (var >= {M}_N_VARS) {{
        return -1;
    }}
    if (W.observed[var] < 0) {{
        return 0;                          /* already unobserved */
    }}
    for (s = {m}_var_slot[var]; s < {m}_var_slot[var + 1u]; ++s) {{
        W.v[ISWHM_P + s] = ISWHM_ONE;
    }}
    iswhm_lookup_none(var);
    W.observed[var] = -1;
    W.have_v = 0u;
    W.have_d = 0u;
    return 0;
}}

/* Both passes are pure functions of the evidence: after one, until an observe or unobserve changes a
   variable, the next returns at once (a cycle whose sensors all read as before costs its observe calls). */
iswhm_word_t iswhm_evaluate(void)
{{
    const {ctype_for(t.up_child)} *cp = {m}_up_child;
    iswhm_word_t *vo;
    uint32_t r, j, k, n, op;
    iswhm_word_t acc;
    if (W.have_v) {{
        return W.f;
    }}
    for (r = 0u; r < {M}_N_UP_RUNS; ++r) {{  /* runs of nodes with one op and fan-in, children first */
        op = {m}_up_run_op[r];
        k = {m}_up_run_k[r];
        n = {m}_up_run_n[r];
        vo = &W.v[{m}_up_run_out[r]];      /* the run stores into consecutive slots */
{_upward_kernels(8, ct.unrolled)}
    }}
    W.f = W.v[{M}_ROOT_V];
{ct.div_prepare()}    {{
        const iswhm_word_t f = W.f;
        W.below_floor = (uint8_t){ct.below_floor};
    }}
    W.have_v = 1u;
    W.have_d = 0u;
    return W.f;
}}

/* The d slots. Invariant: a slot that holds no live derivative holds ZERO -- true when the pass starts
   (every slot is cleared), and kept because a node's slot is cleared right after its d is read, when the
   node is processed. A slot becomes live at its child's first term, which is stored: add(ZERO, t) = t
   bit for bit in every target. A term that is exactly ZERO may be left out (add(x, 0) = x bit for bit):
   a left-out first term leaves the slot at ZERO, which is the child's d in the contract's sequence
   before any term (d starts at ZERO). So every live slot equals the contract's d of its node after the
   same terms in the same order, and a node's d is complete when it is processed (its parents come first). */
{_put_macro(t)}
/* number of set bits of a mask (one turn per set bit: at most {mask_bits}) */
static uint32_t iswhm_bits(uint32_t mk)
{{
    uint32_t n = 0u;
    for (; mk != 0u; mk &= mk - 1u) {{
        ++n;
    }}
    return n;
}}

/* d[c_j] += d[i] * (product of the other children) for the children whose bit is set in mk (their
   entries at ep, in child order), by the contract's prefix/suffix folds: prefixes only up to the last
   such child, suffixes only down to the first. A zero child makes every other term ZERO (left out). */
#if defined(__GNUC__)
__attribute__((noinline))                  /* keeps the run loops' registers free */
#endif
static void iswhm_mul_down(const {vc_type} *vp, const {dc_type} *ep, uint32_t k, iswhm_word_t di, uint32_t mk)
{{
    uint32_t j, e, lo, hi, zeros = 0u, z = 0u;
    iswhm_word_t other, t;
    for (j = 0u; j < k; ++j) {{
        if (ISWHM_IS_ZERO(W.v[vp[j]])) {{
            ++zeros;
            z = j;
        }}
    }}
    if (zeros > 1u || (zeros == 1u && ((mk >> z) & 1u) == 0u)) {{
        return;                            /* every term is mul(d, 0) = 0 */
    }}
    if (zeros == 1u) {{                    /* only child z gets a nonzero term */
        iswhm_word_t p = ISWHM_ZERO, q = ISWHM_ZERO;
        if (z >= 1u) {{
            p = W.v[vp[0]];
            for (j = 1u; j < z; ++j) {{
                p = iswhm_mul(p, W.v[vp[j]]);
            }}
        }}
        if (z + 1u < k) {{
            q = W.v[vp[k - 1u]];
            for (j = k - 1u; j-- > z + 1u;) {{
                q = iswhm_mul(W.v[vp[j]], q);
            }}
        }}
        other = z == k - 1u ? p : (z == 0u ? q : iswhm_mul(p, q));
        e = ep[iswhm_bits(mk & ((1u << z) - 1u))];   /* past the entries of the children before z */
        t = iswhm_mul(di, other);
        ISWHM_PUT(e, t);
        return;
    }}
    lo = 0u;
    while (((mk >> lo) & 1u) == 0u && lo + 1u < k) {{
        ++lo;
    }}
    hi = k - 1u;
    while (((mk >> hi) & 1u) == 0u && hi > lo) {{
        --hi;
    }}
    if (hi >= 1u) {{
        W.pre[1] = W.v[vp[0]];
        for (j = 2u; j <= hi; ++j) {{
            W.pre[j] = iswhm_mul(W.pre[j - 1u], W.v[vp[j - 1u]]);
        }}
    }}
    if (lo + 2u <= k) {{
        W.suf[k - 2u] = W.v[vp[k - 1u]];
        for (j = k - 2u; j-- > lo;) {{
            W.suf[j] = iswhm_mul(W.v[vp[j + 1u]], W.suf[j + 1u]);
        }}
    }}
    for (j = lo; j <= hi; ++j) {{
        if (((mk >> j) & 1u) == 0u) {{
            continue;                      /* no derivative needed below this child */
        }}
        other = j == k - 1u ? W.pre[j] : (j == 0u ? W.suf[j] : iswhm_mul(W.pre[j], W.suf[j]));
        e = *ep++;
        t = iswhm_mul(di, other);
        ISWHM_PUT(e, t);
    }}
}}

/* where the downward runs are in the per-node and per-edge arrays */
typedef struct {{
    const {sl_type} *sp;
    const {vc_type} *vp;
    const {dc_type} *dp;
}} iswhm_cursor_t;

{kernels}
void iswhm_differentiate(void)
{{
    iswhm_cursor_t cur;
    uint32_t k, r, n, mk, cnt, code;
    if (W.have_d) {{
        return;
    }}
    if (!W.have_v) {{
        (void)iswhm_evaluate();
    }}
{_fill4("W.d", "1u", M + "_N_D", t.n_d - 1, "ISWHM_ZERO", "every d slot ZERO (slot 0 is already)")}
    W.d[{M}_ROOT_D] = ISWHM_ONE;
    cur.sp = {m}_dn_self;
    cur.vp = {m}_dn_vc;
    cur.dp = {m}_dn_dc;
    for (r = 0u; r < {M}_N_DN_RUNS; ++r) {{   /* runs of one kernel over the pruned schedule, root first */
        code = {m}_dn_run_code[r];
        cnt = {m}_dn_run_n[r];
        n = code & 0x3fu;                  /* ADD: terms per node; MUL: fan-in (of the downward view) */
        mk = code >> 8;                    /* MUL: bit j set when child j receives a term */
{_downward_dispatch(8)}
    }}
    W.have_d = 1u;
}}

static int iswhm_slot(uint32_t var, uint32_t state, uint32_t *slot)
{{
    if (var >= {M}_N_VARS || state >= (uint32_t)({m}_var_slot[var + 1u] - {m}_var_slot[var])) {{
        return -1;
    }}
    *slot = {m}_var_slot[var] + state;
    return 0;
}}

iswhm_prob_t iswhm_posterior(uint32_t var, uint32_t state)
{{
    uint32_t slot;
    if (iswhm_slot(var, state, &slot) != 0) {{
        return ({ct.prob})0;
    }}
    if (!W.have_d) {{
        iswhm_differentiate();
    }}
    if (ISWHM_IS_ZERO(W.v[ISWHM_P + slot])) {{
        return ({ct.prob})0;
    }}
    return iswhm_div(W.d[{m}_post_d[slot]], W.f);
}}

/* The paper's getPosteriors(): P(x | e) of every state of every health variable, in health order then
   state order, into out[0 .. {M}_N_HEALTH_STATES - 1]; each is iswhm_posterior's word. Returns the count. */
uint32_t iswhm_health_posteriors(iswhm_prob_t *out)
{{
    uint32_t k, s, e, n = 0u;
    if (!W.have_d) {{
        iswhm_differentiate();
    }}
    for (k = 0u; k < {M}_N_HEALTH; ++k) {{
        s = {m}_var_slot[{m}_health[k]];
        e = {m}_var_slot[{m}_health[k] + 1u];
        for (; s < e; ++s) {{
            out[n++] = ISWHM_IS_ZERO(W.v[ISWHM_P + s]) ? ({ct.prob})0 : iswhm_div(W.d[{m}_post_d[s]], W.f);
        }}
    }}
    return n;
}}

iswhm_word_t iswhm_retracted(uint32_t var, uint32_t state)
{{
    uint32_t slot;
    if (iswhm_slot(var, state, &slot) != 0) {{
        return ISWHM_ZERO;
    }}
    if (!W.have_d) {{
        iswhm_differentiate();
    }}
    return W.d[{m}_post_d[slot]];
}}

iswhm_word_t iswhm_evidence_probability(void)
{{
    if (!W.have_v) {{
        (void)iswhm_evaluate();
    }}
    return W.f;
}}

int iswhm_below_floor(void)
{{
    return (int)W.below_floor;
}}

uint32_t iswhm_health_count(void)
{{
    return {M}_N_HEALTH;
}}

uint32_t iswhm_health_var(uint32_t k)
{{
    return k < {M}_N_HEALTH ? (uint32_t){m}_health[k] : 0u;
}}

uint32_t iswhm_state_count(uint32_t var)
{{
    return var < {M}_N_VARS ? (uint32_t)({m}_var_slot[var + 1u] - {m}_var_slot[var]) : 0u;
}}
"""


def render_all(t: Tables, meta: dict) -> dict[str, str]:
    """The four C files, by file name."""
    m = t.model
    return {f"{m}_tables.c": render_tables_c(t, meta), f"{m}_tables.h": render_tables_h(t, meta),
            "iswhm_eval.c": render_eval_c(t, meta), "iswhm_eval.h": render_eval_h(t, meta)}


# ---- parse back ------------------------------------------------------------------------------------
_BANNER = re.compile(r"/\* (\S+): " + re.escape(FORMAT) + r" model=(\S+) target=(\S+)")
_ARRAY = re.compile(r"const\s+(\w+)\s+(\w+)\[(\d+)\]\s*=\s*\{(.*?)\};", re.S)
_SCALAR = re.compile(r"const\s+uint32_t\s+(\w+)_floor_raw\s*=\s*(\d+)u\s*;")
_INT = re.compile(r"^(-?\d+)u?$")
_DERIVATIVES = re.compile(r"/\* downward schedule: derivatives=(health|all) ")
_BFP = re.compile(r"\{\s*0x([0-9a-fA-F]+)u\s*,\s*(-?\d+)\s*\}")


class ParseError(ValueError):
    """The tables file does not have the generated layout; the message names the array and row."""


def parse_tables_c(text: str, var_names=(), var_states=(), check_words: bool = True) -> Tables:
    """Read a generated ``<model>_tables.c`` back into :class:`Tables` (raises :class:`ParseError`).
    The lookup words (lk_val, lk_none) are derived from the parameters: with ``check_words`` a file whose
    words are not the ones its own parameters give is refused; without, they are kept for
    :func:`lookup_word_problems` (the verifier checks the parameters against the certified circuit first,
    so a changed parameter is reported as itself, not as the lookups it changes)."""
    from iswhm_dsl.targets.base import get_target

    head = _BANNER.search(text)
    if not head:
        other = re.search(r"/\* \S+: (iswhm-tables/\d+) ", text)
        if other:
            raise ParseError(f"line 1: {other.group(1)} tables, this iswhm reads {FORMAT}: regenerate them with "
                             "`iswhm tables`")
        raise ParseError(f"line 1: not a generated tables file (no '{FORMAT}' banner)")
    model, target_name = head.group(2), head.group(3)
    try:
        target = get_target(target_name)
    except ValueError as exc:
        raise ParseError(f"line 1: {exc}") from None
    arrays: dict[str, list] = {}
    for match in _ARRAY.finditer(text):
        name, length, body = match.group(2), int(match.group(3)), match.group(4)
        if not name.startswith(model + "_"):
            raise ParseError(f"array {name} does not carry the model prefix {model}_")
        key = name[len(model) + 1:]
        line = text.count("\n", 0, match.start()) + 1
        if key in ("param",) + LOOKUP_WORDS:
            values = [] if body.strip() == "0" else _parse_params(body, target, name, line)   # { 0 }: empty
        else:
            values = []
            for k, tok in enumerate(x.strip() for x in body.split(",")):
                hit = _INT.match(tok)
                if not hit:
                    raise ParseError(f"{name} row {k} (line {line}): {tok!r} is not an integer")
                values.append(int(hit.group(1)))
        if len(values) != length and not (length == 1 and not values):
            raise ParseError(f"{name} (line {line}): {len(values)} values for a declared length of {length}")
        arrays[key] = values
    missing = [k for k in ("op", "ofs", "child", "arg", "param", "slot_node", "var_slot", "clamp", "health")
               + LOOKUP_WORDS if k not in arrays]
    if missing:
        raise ParseError(f"missing table(s): {', '.join(model + '_' + k for k in missing)}")
    floor = _SCALAR.search(text)
    if not floor:
        raise ParseError(f"missing {model}_floor_raw")
    mode = _DERIVATIVES.search(text)
    if not mode or any(k not in arrays for k in DERIVED_ARRAYS):
        raise ParseError(f"missing a schedule ({', '.join(model + '_' + k for k in DERIVED_ARRAYS)} and the "
                         "derivatives= line)")
    n = len(arrays["op"])
    t = Tables(model, target, tuple(arrays["op"]), tuple(arrays["ofs"]), tuple(arrays["child"]),
               tuple(arrays["arg"]), tuple(arrays["param"]), tuple(arrays["slot_node"]),
               tuple(arrays["var_slot"]), tuple(arrays["clamp"]), tuple(arrays["health"]), n - 1,
               int(floor.group(2)), tuple(var_names), tuple(tuple(s) for s in var_states), mode.group(1))
    if not t.problems():                        # the schedule is derived data: it must be the tables' own
        for key in DERIVED_ARRAYS:
            want = getattr(t, key)
            got = arrays[key] if want else []         # an empty C array is written as { 0 }
            for k in range(max(len(want), len(got))):
                if k >= len(want) or k >= len(got) or want[k] != got[k]:
                    raise ParseError(f"{model}_{key} row {k}: {got[k] if k < len(got) else '(missing)'} is not the "
                                     f"schedule the tables give ({want[k] if k < len(want) else '(none)'})")
        object.__setattr__(t, "_file_words", {key: tuple(arrays[key]) for key in LOOKUP_WORDS})
        problems = lookup_word_problems(t)
        if check_words and problems:
            raise ParseError(f"{model}_{problems[0]}")
    return t


def lookup_word_problems(t: Tables) -> list[str]:
    """Where a parsed file's lookup words differ from the ones its tables give ("lk_val row 7: ..."; empty
    when they agree)."""
    out = []
    for key, got in getattr(t, "_file_words", {}).items():
        want = getattr(t, key)
        k = next((k for k in range(max(len(want), len(got)))
                  if k >= len(want) or k >= len(got) or not same_word(want[k], got[k])), None)
        if k is not None:
            out.append(f"{key} row {k}: {got[k] if k < len(got) else '(missing)'} is not the word the "
                       f"tables give ({want[k] if k < len(want) else '(none)'})")
    return out


def _parse_params(body: str, target, name: str, line: int) -> list:
    if target.kind == "bfp":
        return [(int(a, 16), int(b)) for a, b in _BFP.findall(body)]
    out = []
    for k, tok in enumerate(x.strip() for x in body.split(",")):
        try:
            if target.kind == "float":
                if not tok.endswith("f"):
                    raise ValueError(tok)
                out.append(np.float32(float.fromhex(tok[:-1])))
            else:
                out.append(int(tok.rstrip("u")))
        except ValueError:
            raise ParseError(f"{name} row {k} (line {line}): {tok!r} is not a {target.name} literal") from None
    return out


_DEFINE = re.compile(r"#define\s+(\w+)_(N_NODES|N_EDGES|N_PARAMS|N_VARS|N_SLOTS|N_HEALTH|N_HEALTH_STATES|MAX_FANIN|ROOT|N_DOWN|N_UP_RUNS"
                     r"|N_DN_RUNS|N_CLAMPED|N_V|N_D|ROOT_V|ROOT_D)\s+(\d+)u")


def header_problems(t: Tables, header: str) -> list[str]:
    """Where ``<model>_tables.h`` disagrees with the tables (its sizes size the work buffer)."""
    want = {"N_NODES": t.n_nodes, "N_EDGES": len(t.child), "N_PARAMS": len(t.param), "N_VARS": t.n_vars,
            "N_SLOTS": t.n_slots, "N_HEALTH": len(t.health), "N_HEALTH_STATES": t.n_health_states,
            "MAX_FANIN": t.max_fanin, "ROOT": t.root,
            "N_DOWN": len(t.down), "N_UP_RUNS": len(t.up_run_n), "N_DN_RUNS": len(t.dn_run_n),
            "N_CLAMPED": len(t.clamped), "N_V": t.n_v, "N_D": t.n_d,
            "ROOT_V": t.root_v, "ROOT_D": t.root_d}
    got = {k: int(v) for _, k, v in _DEFINE.findall(header)}
    return [f"{t.model.upper()}_{k} is {got.get(k, 'missing')}, the tables need {v}" for k, v in want.items()
            if got.get(k) != v]


__all__ = ["CTarget", "DOWNWARD", "ParseError", "UPWARD", "c_target", "header_problems", "lookup_word_problems",
           "parse_tables_c", "render_all"]
