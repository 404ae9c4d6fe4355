"""What every numeric target of the runtime shares (docs/fixed-point.md): the :class:`Target` protocol
with the attributes the tables, the verifier and the renderer read instead of asking which format it
is, exact rounding helpers, and :class:`CTarget`, the target's C snippets, with the reciprocal-based
posterior division the integer formats share.

One format a file: :mod:`.q` (q15, q31, qW@F), :mod:`.float32`, :mod:`.bfp32`; :mod:`.registry` names
them. A target's ``v*`` methods are its operations on NumPy vectors (one value per evidence set), the
others on Python scalars; both are bit-exact twins of the generated C.
"""
from __future__ import annotations

from fractions import Fraction


def round_half_up(x: Fraction) -> int:
    """Nearest integer to a non-negative Fraction, ties away from zero."""
    if x < 0:
        raise ValueError(f"negative value {x}")
    return (2 * x.numerator + x.denominator) // (2 * x.denominator)


def floor_log2(x: Fraction) -> int:
    """The integer t with 2^t <= x < 2^(t+1), for x > 0."""
    n, d = x.numerator, x.denominator
    t = n.bit_length() - d.bit_length()
    if (n << max(-t, 0)) < (d << max(t, 0)):
        t -= 1
    return t


class Target:
    """A numeric target: subclasses fix the raw format and the exact operation semantics.

    The attributes below are what code outside the target may ask of it (rather than its ``kind``,
    which only names the format in files: certificates, bounds reports)."""

    name: str = ""
    kind: str = ""                          # "fixed" | "float" | "bfp": the format's name in output files
    word_bits: int = 0
    word_bytes: int = 0                     # bytes of one C word (iswhm_word_t)
    exact_add: bool = False                 # add is exact integer arithmetic mod 2^w (q formats)
    has_floor: bool = False                 # the runtime flags P(e) below a certified floor (raw f < floor_raw)
    absolute_errors: bool = False           # errors are bounded absolutely (ProbLP; the q formats), else relatively
    parameterised: bool = False             # its fractional bits are a parameter (qW@F, --bits)
    posterior_frac_bits: int = 0            # a raw posterior is value * 2^posterior_frac_bits
    float_posterior: bool = False           # the raw posterior is a binary32, not an integer
    unit_roundoff: Fraction | None = None   # relative error of one rounded mul (None: absolute, q formats)
    unit_roundoff_add: Fraction | None = None   # likewise of one add
    literal_width: int = 10                 # C word literals per line of a generated const array
    # error-model constants of the relative (rounded) targets, read by verify/analysis/relative_error.py
    subnormal_abs_error: Fraction = Fraction(0)   # absolute rounding error below the normal range
    min_normal_log2: int | None = None      # log2 of the smallest value the relative error model holds for
    division_truncates: bool = False        # the posterior division truncates (then rounds to Q1.31)

    def is_zero(self, x):
        """Whether raw word(s) ``x`` are ZERO (a scalar, or elementwise on a vector)."""
        return x == 0

    @property
    def one(self):
        return self.from_fraction(Fraction(1))

    @property
    def zero(self):
        return self.from_fraction(Fraction(0))

    @property
    def c(self) -> CTarget:
        """The target's C snippets."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"<target {self.name}>"

    def __eq__(self, other) -> bool:
        return isinstance(other, Target) and other.name == self.name

    def __hash__(self) -> int:
        return hash(self.name)


# ---- the C side ------------------------------------------------------------------------------------
# The posterior division (every target but float32) divides by the same f many times a cycle, so it works
# from a reciprocal of f computed once, where f is set (docs/tables.md, "Posterior division"): with the
# divisor normalised to fn = f << z (top bit of the w-bit word set) and v = floor((2^(2w) - 1) / fn) - 2^w,
# the estimate u1 + ((u1 * v) >> w) of floor(U / fn) (u1 = U >> w < fn) is never above the quotient and at
# most 3 below it (1 below when U's low word is 0), so the exact quotient takes a bounded number of
# correction steps on the exactly computed remainder.
_RECIPROCAL_STEP = """        t = fm - r;
        q <<= 1;
        if (r >= t) {
            r -= t;
            q |= 1u;
        } else {
            r += r + 1u;
        }
"""


def reciprocal_c(w: int, shift: bool) -> str:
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


def quot_c(w: int, wide: str, corrections: int) -> str:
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
    """What differs between targets in the generated C: the word type, ONE/ZERO, the zero test, the
    literal syntax and the mul / add / div snippets (the Python target is their bit-exact twin)."""

    word = "uint32_t"
    prob = "uint32_t"
    prob_format = "the word format"         # what a posterior is, for the header's comment
    zero_test = "((x) == 0u)"
    div_state: tuple[str, ...] = ()         # the work buffer's fields of the per-cycle division state
    div_operand = "(uint32_t)W.f"           # what iswhm_div_prepare takes
    # fan-ins with a straight-line upward kernel: a q word op is a few instructions, so up to 6 (the
    # rover's widest); bfp32's and float32's inlined ops would grow the code by ~3 KB for ~2 % (bfp32)
    unrolled = (2, 3, 4, 5, 6)

    def __init__(self, target: Target):
        self.target = target

    @property
    def below_floor(self) -> str:
        """The C expression of the below-floor flag on f."""
        if self.target.has_floor:
            return "(ISWHM_IS_ZERO(f) || (f) < ISWHM_FLOOR_RAW)"
        return "(ISWHM_IS_ZERO(f))"

    # The C API's misuse sentinels (docs/tables.md, "The C API"): a posterior is at most ONE and a word
    # never reaches the all-ones pattern (it would be 2^(w-F) - 2^-F, at least 2), so that pattern is neither.
    _ALL_ONES = {"uint32_t": "0xFFFFFFFFu", "uint16_t": "0xFFFFu"}

    @property
    def bad_prob(self) -> str:
        """What iswhm_posterior returns for a bad index (above ONE: never a posterior)."""
        return f"(({self.prob}){self._ALL_ONES[self.prob]})"

    @property
    def bad_word(self) -> str:
        """What iswhm_retracted returns for a bad index (never a word the passes produce)."""
        return f"(({self.word}){self._ALL_ONES[self.word]})"

    @property
    def is_bad_word(self) -> str:
        return f"((x) == {self._ALL_ONES[self.word]})"

    def typedef(self) -> str:
        """The header's definition of iswhm_word_t."""
        return f"typedef {self.word} iswhm_word_t;"

    def describe(self) -> str:
        raise NotImplementedError

    def defines(self) -> str:
        return "#define ISWHM_ONE ((iswhm_word_t)1u << ISWHM_FRAC_BITS)\n#define ISWHM_ZERO ((iswhm_word_t)0u)\n"

    def literal(self, raw) -> str:
        return f"{int(raw)}u"

    def split_literals(self, body: str) -> list:
        """The literal tokens of a generated array's body (inverse of the array writer)."""
        return [x.strip() for x in body.split(",")]

    def parse_literal(self, tok):
        """The raw value of one token of :meth:`split_literals` (ValueError when it is not a literal)."""
        return int(tok.rstrip("u"))

    def ops(self) -> str:
        """iswhm_mul / iswhm_add and their helpers (emitted before the work buffer)."""
        raise NotImplementedError

    def div_fields(self) -> str:
        """The work buffer's fields of the per-cycle division state (one declaration a line)."""
        return "".join(f"    {x}\n" for x in self.div_state)

    def div_prepare(self) -> str:
        """The line run where f is set (iswhm_evaluate): the per-cycle division state, or ''."""
        if not self.div_state:
            return ""
        return f"    iswhm_div_prepare({self.div_operand});              /* reciprocal of f for the posteriors */\n"

    def div_ops(self) -> str:
        """iswhm_div (and its per-cycle preparation), emitted after the work buffer it reads."""
        raise NotImplementedError
