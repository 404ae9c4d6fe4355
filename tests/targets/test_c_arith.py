"""The generated word operations (each target's CTarget snippets, ``target.c``: iswhm_mul, iswhm_add, the per-cycle
reciprocal and iswhm_div) compiled alone with gcc and run on >= 10^5 operand pairs per target in one
program run: exhaustive edge cases (every pair of edge mantissas at every alignment, every q15 divisor),
adversarial cases (rounding carries, quotients at a rounding tie, estimates that need a correction) and
seeded random values. Oracle: the Python twin (the target's module; its vector forms, themselves checked against
the scalar forms here). The reciprocal estimate's bound (docs/tables.md, "Posterior division") is checked
exhaustively on 8-bit words. Skipped without a C compiler."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from iswhm_dsl.targets.registry import TARGET_NAMES, get_target
from oracles.c_harness import GCC_FLAGS, need_gcc

OP_MUL, OP_ADD, OP_DIV = 0, 1, 2
RECORD = np.dtype([("op", "<u4"), ("am", "<u4"), ("ae", "<i4"), ("bm", "<u4"), ("be", "<i4")])
RESULT = np.dtype([("m", "<u4"), ("e", "<i4")])
M31, M32 = 1 << 31, 1 << 32

PROGRAM = r"""#include <stdio.h>
#include <stdint.h>
%(word)s
typedef %(prob)s iswhm_prob_t;
%(defines)s#define ISWHM_IS_ZERO(x) %(zero)s
%(ops)s
static struct {
    iswhm_word_t f;
%(fields)s} W;
%(div)s
/* stdin: records (op, a.m, a.e, b.m, b.e); stdout: (m, e) of the result (q formats: e = 0) */
int main(void)
{
    struct { uint32_t op, am; int32_t ae; uint32_t bm; int32_t be; } rec;
    struct { uint32_t m; int32_t e; } out;
    iswhm_word_t a = ISWHM_ZERO, b = ISWHM_ONE, r;
    (void)a;
    (void)b;
    while (fread(&rec, sizeof rec, 1, stdin) == 1) {
        %(load)s
        out.e = 0;
        if (rec.op == 2u) {
            W.f = b;
%(prepare)s            out.m = (uint32_t)iswhm_div(a, b);
        } else {
            r = rec.op == 0u ? iswhm_mul(a, b) : iswhm_add(a, b);
            %(store)s
        }
        fwrite(&out, sizeof out, 1, stdout);
    }
    return 0;
}
"""


def program(target) -> str:
    ct = target.c
    bfp = target.kind == "bfp"
    word = ("typedef struct { uint32_t m; int32_t e; } iswhm_word_t;" if bfp else f"typedef {ct.word} iswhm_word_t;")
    load = ("a.m = rec.am; a.e = rec.ae; b.m = rec.bm; b.e = rec.be;" if bfp else
            "a = (iswhm_word_t)rec.am; b = (iswhm_word_t)rec.bm;")
    store = "out.m = r.m; out.e = r.e;" if bfp else "out.m = (uint32_t)r;"
    return PROGRAM % {"word": word, "prob": ct.prob, "defines": ct.defines(), "zero": ct.zero_test, "ops": ct.ops(),
                      "fields": ct.div_fields(), "div": ct.div_ops(), "load": load, "store": store,
                      "prepare": "        " + ct.div_prepare().lstrip()}


def run_c(target, records: np.ndarray, tmp_path) -> np.ndarray:
    gcc = need_gcc()
    src = tmp_path / "arith.c"
    src.write_text(program(target))
    exe = tmp_path / "arith"
    r = subprocess.run([gcc, *GCC_FLAGS, str(src), "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(exe)], input=records.tobytes(), capture_output=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = np.frombuffer(r.stdout, dtype=RESULT)
    assert len(out) == len(records)
    return out


def records(op: int, a, b) -> np.ndarray:
    """Records of one op; a and b are (m, e) pairs of arrays (q formats: e = 0)."""
    rec = np.zeros(len(a[0]), dtype=RECORD)
    rec["op"] = op
    rec["am"], rec["ae"], rec["bm"], rec["be"] = a[0], a[1], b[0], b[1]
    return rec


def twin(target, rec: np.ndarray) -> np.ndarray:
    """The Python twin's results (vector forms) for records of any ops."""
    out = np.zeros(len(rec), dtype=RESULT)
    for op in (OP_MUL, OP_ADD, OP_DIV):
        sel = rec["op"] == op
        if target.kind == "bfp":
            a = (rec["am"][sel].astype(np.uint64), rec["ae"][sel].astype(np.int64))
            b = (rec["bm"][sel].astype(np.uint64), rec["be"][sel].astype(np.int64))
        else:
            a, b = rec["am"][sel].astype(np.uint64), rec["bm"][sel].astype(np.uint64)
        if op == OP_DIV:
            out["m"][sel] = target.vposterior(a, b)[0]
        else:
            r = (target.vmul if op == OP_MUL else target.vadd)(a, b)
            if target.kind == "bfp":
                out["m"][sel], out["e"][sel] = r[0], r[1]
            else:
                out["m"][sel] = r
    return out


def scalar_twin(target, rec) -> tuple[int, int]:
    if target.kind == "bfp":
        a, b = (int(rec["am"]), int(rec["ae"])), (int(rec["bm"]), int(rec["be"]))
    else:
        a, b = int(rec["am"]), int(rec["bm"])
    if rec["op"] == OP_DIV:
        return int(target.posterior(a, b)[0]), 0
    r = (target.mul if rec["op"] == OP_MUL else target.add)(a, b)
    return (int(r[0]), int(r[1])) if target.kind == "bfp" else (int(r), 0)


def compare(target, rec, tmp_path, rng) -> None:
    got, want = run_c(target, rec, tmp_path), twin(target, rec)
    for k in rng.choice(len(rec), size=min(len(rec), 3000), replace=False):   # the oracle's vector form
        assert (int(want["m"][k]), int(want["e"][k])) == scalar_twin(target, rec[k]), rec[k]
    bad = np.flatnonzero((got["m"] != want["m"]) | (got["e"] != want["e"]))
    if len(bad):
        k = bad[0]
        pytest.fail(f"{len(bad)} of {len(rec)} differ; first: op {rec['op'][k]} a=({rec['am'][k]:#x}, {rec['ae'][k]}) "
                    f"b=({rec['bm'][k]:#x}, {rec['be'][k]}): C ({got['m'][k]:#x}, {got['e'][k]}), "
                    f"twin ({want['m'][k]:#x}, {want['e'][k]})")


# ---- bfp32 ------------------------------------------------------------------------------------------------
EDGE_M = np.array([M31, M31 + 1, M31 + 2, M31 + 3, 3 << 30, 0xB504F333, 0xB504F334, 0xAAAAAAAA, 0xC0000001,
                   0xFFFF0000, 0xFFFF8000, M32 - 4, M32 - 3, M32 - 2, M32 - 1], dtype=np.uint64)


def normalised(rng, n):
    return rng.integers(M31, M32, size=n, dtype=np.uint64)


def pairs(x, y):
    return np.repeat(x, len(y)), np.tile(y, len(x))


def bfp_mul_cases(rng):
    am, bm = pairs(EDGE_M, EDGE_M)
    ea = np.tile(np.array([-31, 0, -3000, 1 << 20]), len(am))
    eb = np.tile(np.array([-31, 0, 17, -(1 << 20)]), len(am))
    am, bm = np.repeat(am, 4), np.repeat(bm, 4)
    n = 40000
    rm, rb = normalised(rng, n), normalised(rng, n)
    # products just below 2^63 (the only case whose rounding carries out) and at the 2^62 / 2^63 boundaries
    xa = normalised(rng, 3 * 5000)
    target = np.concatenate([np.full(5000, (1 << 63) - (1 << 30)), np.full(5000, 1 << 63), np.full(5000, 1 << 62)])
    xb = np.array([min(max(-(-int(t) // int(x)), M31), M32 - 1) for t, x in zip(target, xa)], dtype=np.uint64)
    xb = xb - (np.arange(len(xb)) % 2).astype(np.uint64)                      # and one below
    xb = np.maximum(xb, np.uint64(M31))
    zm = np.concatenate([np.zeros(50, np.uint64), normalised(rng, 50)])
    m_a = np.concatenate([am, rm, xa, zm])
    m_b = np.concatenate([bm, rb, xb, zm[::-1]])
    e_a = np.concatenate([ea, rng.integers(-4000, 200, n), rng.integers(-200, 0, len(xa)), np.zeros(100, np.int64)])
    e_b = np.concatenate([eb, rng.integers(-4000, 200, n), rng.integers(-200, 0, len(xa)), rng.integers(-50, 0, 100)])
    e_a = np.where(m_a == 0, 0, e_a)
    return records(OP_MUL, (m_a, e_a), (m_b, e_b))


def bfp_add_cases(rng):
    am, bm = pairs(EDGE_M, EDGE_M)
    ds = np.arange(0, 72)
    am, bm = np.repeat(am, len(ds)), np.repeat(bm, len(ds))
    d = np.tile(ds, len(EDGE_M) ** 2)
    ea = rng.integers(-3000, 100, len(am))
    first = (np.arange(len(am)) % 2) == 0                    # the larger exponent first or second
    e_hi, e_lo = ea, ea - d
    n = 40000
    rm, rb = normalised(rng, n), normalised(rng, n)
    re = rng.integers(-3000, 100, n)
    rd = rng.integers(0, 40, n)
    # sums whose rounding carries out of 32 bits: ma + (mb >> d) = 2^32 - 1 with bit d-1 of mb set
    k = 5000
    wd = rng.integers(1, 33, k)
    wb = normalised(rng, k) | (np.uint64(1) << (wd - 1).astype(np.uint64))
    wa = np.uint64(M32 - 1) - (wb >> wd.astype(np.uint64))
    we = rng.integers(-500, 0, k)
    zm = normalised(rng, 100)
    ze = rng.integers(-100, 0, 100)
    m_a = np.concatenate([np.where(first, am, bm), rm, wa, zm, np.zeros(100, np.uint64)])
    m_b = np.concatenate([np.where(first, bm, am), rb, wb, np.zeros(100, np.uint64), zm])
    e_a = np.concatenate([np.where(first, e_hi, e_lo), re, we, ze, np.zeros(100, np.int64)])
    e_b = np.concatenate([np.where(first, e_lo, e_hi), re - rd, we - wd, np.zeros(100, np.int64), ze])
    return records(OP_ADD, (m_a, e_a), (m_b, e_b))


def bfp_div_cases(rng):
    am, bm = pairs(EDGE_M, EDGE_M)
    ss = np.arange(-40, 6)                                   # ed - ef
    am, bm = np.repeat(am, len(ss)), np.repeat(bm, len(ss))
    s = np.tile(ss, len(EDGE_M) ** 2)
    n = 40000
    rm, rf = normalised(rng, n), normalised(rng, n)
    rs = rng.integers(-36, 3, n)
    near = normalised(rng, 6000)                             # md = mf, mf +- 1, mf +- 2
    delta = np.tile(np.array([-2, -1, 0, 1, 2, 0], dtype=np.int64), 1000)
    nd = np.clip(near.astype(np.int64) + delta, M31, M32 - 1).astype(np.uint64)
    ns = rng.integers(-34, 1, 6000)
    zm = normalised(rng, 100)
    m_d = np.concatenate([am, rm, nd, zm, np.zeros(100, np.uint64)])
    m_f = np.concatenate([bm, rf, near, np.zeros(100, np.uint64), zm])
    e_f = rng.integers(-3000, 100, len(m_d))
    e_d = e_f + np.concatenate([s, rs, ns, np.zeros(200, np.int64)])
    e_d = np.where(m_d == 0, 0, e_d)
    e_f = np.where(m_f == 0, 0, e_f)
    return records(OP_DIV, (m_d, e_d), (m_f, e_f))


def test_bfp32_ops_equal_the_twin(tmp_path):
    rng = np.random.default_rng(20260517)
    rec = np.concatenate([bfp_mul_cases(rng), bfp_add_cases(rng), bfp_div_cases(rng)])
    assert len(rec) >= 10 ** 5
    compare(get_target("bfp32"), rec, tmp_path, rng)


# ---- q formats --------------------------------------------------------------------------------------------
def q_cases(target, rng):
    W, F = target.word_bits, target.frac_bits
    top = 1 << W
    edge = np.array(sorted({0, 1, 2, 3, (1 << F) - 1, 1 << F, (1 << F) + 1, top // 2 - 1, top // 2, top - 2, top - 1}),
                    dtype=np.uint64)
    ea, eb = pairs(edge, edge)
    n = 20000
    ra, rb = rng.integers(0, top, n, dtype=np.uint64), rng.integers(0, top, n, dtype=np.uint64)
    zero = np.zeros(1, np.uint64)
    out = [records(OP_MUL, (np.concatenate([ea, ra]), zero), (np.concatenate([eb, rb]), zero)),
           records(OP_ADD, (np.concatenate([ea, ra]), zero), (np.concatenate([eb, rb]), zero))]
    if W == 16:                                              # every divisor, d at and around the limits
        f = np.arange(0, top, dtype=np.uint64)
        ds = [np.zeros_like(f), np.ones_like(f), f // 2, f // 2 + 1, (f + 1) // 2, f - 1, f - 2, f, f + 1,
              np.full_like(f, top - 1)] + [(rng.random(len(f)) * f).astype(np.uint64) for _ in range(6)]
        fd = np.concatenate([f] * len(ds))
        dd = np.concatenate(ds) & np.uint64(top - 1)
    else:                                                    # divisors of every magnitude
        n = 60000
        f = np.maximum((2.0 ** rng.uniform(0, 32, n)).astype(np.uint64), np.uint64(1))
        f = np.minimum(f, np.uint64(top - 1))
        d = np.minimum((rng.random(n) * f.astype(np.float64)).astype(np.uint64), f - np.uint64(1))
        d = np.where(rng.random(n) < 0.1, np.minimum(f + np.uint64(1), np.uint64(top - 1)), d)
        fd, dd = np.concatenate([f, edge, np.full(len(edge), top - 1, np.uint64)]), np.concatenate([d, edge, edge])
    # quotients at a rounding tie: d 2^F + f/2 within one of a multiple of f
    k = 20000
    ft = rng.integers(2, top, k, dtype=np.uint64)
    qt = (rng.random(k) * (1 << F)).astype(np.uint64)
    base = (qt * ft - ft // np.uint64(2)) >> np.uint64(F)
    dt = np.minimum(base + rng.integers(0, 3, k).astype(np.uint64), ft - np.uint64(1))
    fd, dd = np.concatenate([fd, ft]), np.concatenate([dd, dt])
    out.append(records(OP_DIV, (dd, zero), (fd, zero)))
    return np.concatenate(out)


@pytest.mark.parametrize("name", ["q15@14", "q15", "q15@8", "q15@1", "q31@30", "q31", "q31@16", "q31@1"])
def test_q_ops_equal_the_twin(tmp_path, name):
    target = get_target(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    rec = q_cases(target, rng)
    assert len(rec) >= 10 ** 5
    compare(target, rec, tmp_path, rng)


# ---- the reciprocal estimate, exhaustively on 8-bit words ---------------------------------------------------
def test_reciprocal_estimate_bound_exhaustive_on_8_bit_words():
    """For every normalised w-bit divisor fn and every U = u1 2^w + u0 < fn 2^w (w = 8), the estimate the C
    uses, u1 + ((u1 v) >> w) with v = floor((2^(2w) - 1) / fn) - 2^w, is in [q - 3, q] for q = floor(U / fn),
    and in [q - 1, q] when u0 = 0 (the bfp32 numerators): the correction counts iswhm_quot allows."""
    w = 8
    fn = np.arange(1 << (w - 1), 1 << w, dtype=np.int64)
    v = ((1 << (2 * w)) - 1) // fn - (1 << w)
    assert v.min() >= 0 and v.max() < (1 << w)
    u1 = np.arange(0, 1 << w, dtype=np.int64)
    F, U1 = np.meshgrid(fn, u1, indexing="ij")
    V = np.broadcast_to(v[:, None], F.shape)
    ok = U1 < F
    est = U1 + ((U1 * V) >> w)
    worst, worst0 = 0, 0
    for u0 in range(1 << w):
        q = ((U1 << w) + u0) // F
        lag = np.where(ok, q - est, 0)
        assert lag.min() >= 0
        worst = max(worst, int(lag.max()))
        if u0 == 0:
            worst0 = int(lag.max())
    assert worst <= 3 and worst0 <= 1
    assert worst0 == 1                                      # the correction step is needed (not dead code)


def test_reciprocal_matches_its_definition(tmp_path):
    """W.div_v and W.div_z after iswhm_div_prepare, for q31 and bfp32, against floor((2^64 - 1) / fn) - 2^32."""
    gcc = need_gcc()
    rng = np.random.default_rng(7)
    f = np.concatenate([np.arange(1, 70, dtype=np.uint64), rng.integers(1, M32, 20000, dtype=np.uint64),
                        (np.uint64(1) << np.arange(32, dtype=np.uint64)), np.array([M32 - 1], np.uint64)])
    for name in ("q31", "bfp32"):
        target = get_target(name)
        src = program(target).split("/* stdin:")[0] + r"""
int main(void)
{
    uint32_t f;
    while (fread(&f, sizeof f, 1, stdin) == 1) {
        uint32_t z = 0u;
        iswhm_div_prepare(f);
        %s
        fwrite(&W.div_v, sizeof W.div_v, 1, stdout);
        fwrite(&z, sizeof z, 1, stdout);
    }
    return 0;
}
""" % ("z = W.div_z;" if name == "q31" else "")
        (tmp_path / "r.c").write_text(src)
        exe = tmp_path / "r"
        flags = [*GCC_FLAGS, "-Wno-unused-function", "-Wno-unused-const-variable"]    # mul/add/div unused here
        r = subprocess.run([gcc, *flags, str(tmp_path / "r.c"), "-o", str(exe)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        ff = f if name == "q31" else np.maximum(f, np.uint64(M31))
        r = subprocess.run([str(exe)], input=ff.astype(np.uint32).tobytes(), capture_output=True, timeout=60)
        got = np.frombuffer(r.stdout, dtype=np.uint32).reshape(-1, 2)
        for k, x in enumerate(ff.tolist()):
            z = 32 - x.bit_length() if name == "q31" else 0
            fn = x << z
            assert got[k, 1] == z and got[k, 0] == ((1 << 64) - 1) // fn - (1 << 32), x


def test_division_state_bytes_match_the_fields():
    """The RAM figure's division state counts the fields each target's C declares: q formats a
    uint32_t reciprocal and a uint8_t shift, bfp32 the reciprocal alone, float32 nothing (by hand)."""
    from iswhm_dsl.tables.layout import Tables
    expected = {"q15": 5, "q31": 5, "bfp32": 4, "float32": 0}
    for name in TARGET_NAMES:
        target = get_target(name)
        tables = Tables.__new__(Tables)
        tables.target = target
        assert tables.div_state_bytes == expected[target.base if hasattr(target, "base") else name], name


EXHAUSTIVE_Q15 = r"""
/* every (d, f) pair of 16-bit words: iswhm_div against the contract's quotient written out */
int main(void)
{
    uint32_t d, f, bad = 0u;
    for (f = 0u; f < 65536u; ++f) {
        W.f = (iswhm_word_t)f;
%(prepare)s        for (d = 0u; d < 65536u; ++d) {
            uint32_t want = f == 0u ? 0u : ((d << %(F)du) + (f >> 1)) / f;
            if (want > (1u << %(F)du)) {
                want = 1u << %(F)du;
            }
            if ((uint32_t)iswhm_div((iswhm_word_t)d, (iswhm_word_t)f) != want) {
                ++bad;
            }
        }
    }
    printf("%%u\n", bad);
    return 0;
}
"""


@pytest.mark.slow
@pytest.mark.parametrize("name", ["q15@14", "q15"])
def test_q15_division_exhaustive(tmp_path, name):
    """All 2^32 (d, f) pairs of q15 words: the reciprocal division equals the contract's formula."""
    gcc = need_gcc()
    target = get_target(name)
    ct = target.c
    src = program(target).split("/* stdin:")[0] + EXHAUSTIVE_Q15 % {
        "prepare": "        " + ct.div_prepare().lstrip(), "F": target.frac_bits}
    (tmp_path / "x.c").write_text(src)
    flags = [*GCC_FLAGS, "-Wno-unused-function", "-Wno-unused-const-variable"]
    r = subprocess.run([gcc, *flags, str(tmp_path / "x.c"), "-o", str(tmp_path / "x")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(tmp_path / "x")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "0", r.stdout
