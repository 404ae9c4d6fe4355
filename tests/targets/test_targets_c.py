"""Op semantics against C: the contract's formulas written verbatim in C99, built with gcc, run on random
operands; the targets (scalar and vector forms) must give the same bits. Skipped without a C compiler."""
from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from iswhm_dsl.targets.registry import get_target

C_SOURCE = r"""
#include <stdint.h>
#include <stddef.h>

typedef struct { uint32_t m; int32_t e; } bfp;

static uint32_t qmul(uint32_t a, uint32_t b, int F, int W) {
    uint64_t p = (uint64_t)a * b;
    uint64_t r = (p + ((uint64_t)1 << (F - 1))) >> F;
    return W == 16 ? (uint16_t)r : (uint32_t)r;
}
static uint32_t qpost(uint32_t d, uint32_t f, int F) {
    uint64_t q;
    if (f == 0) return 0;
    q = (((uint64_t)d << F) + (f >> 1)) / f;
    return q > ((uint64_t)1 << F) ? (uint32_t)1 << F : (uint32_t)q;
}
static bfp bround(uint64_t S, int32_t ebase) {
    bfp r;
    int sh = (S >> 63) ? 32 : 31;
    uint64_t m = (S >> sh) + ((S >> (sh - 1)) & 1u);
    r.e = ebase + sh;
    if (m == ((uint64_t)1 << 32)) { m = (uint64_t)1 << 31; r.e += 1; }
    r.m = (uint32_t)m;
    return r;
}
static bfp bmul(bfp a, bfp b) {
    uint64_t p = (uint64_t)a.m * b.m;
    bfp z = {0, 0};
    if (p == 0) return z;
    return bround(p, a.e + b.e);
}
static bfp badd(bfp a, bfp b) {
    bfp t;
    int32_t d;
    uint64_t A, B;
    if (a.m == 0) return b;
    if (b.m == 0) return a;
    if (a.e < b.e) { t = a; a = b; b = t; }
    d = a.e - b.e;
    A = (uint64_t)a.m << 31;
    B = d >= 63 ? 0 : ((uint64_t)b.m << 31) >> d;
    return bround(A + B, a.e - 31);
}
static uint32_t bpost(bfp d, bfp f) {
    uint64_t q, r;
    int32_t s;
    if (f.m == 0 || d.m == 0) return 0;
    q = ((uint64_t)d.m << 32) / f.m;
    s = d.e - f.e - 1;
    if (s >= 0) r = q << (s > 2 ? 2 : s);
    else if (-s > 63) r = 0;
    else r = (q + ((uint64_t)1 << (-s - 1))) >> (-s);
    return r > ((uint64_t)1 << 31) ? (uint32_t)1 << 31 : (uint32_t)r;
}

void q_ops(size_t n, const uint32_t *a, const uint32_t *b, int F, int W, uint32_t *mul, uint32_t *add,
           uint32_t *post) {
    size_t i;
    for (i = 0; i < n; i++) {
        mul[i] = qmul(a[i], b[i], F, W);
        add[i] = W == 16 ? (uint16_t)(a[i] + b[i]) : (uint32_t)(a[i] + b[i]);
        post[i] = qpost(a[i], b[i], F);
    }
}
void bfp_ops(size_t n, const uint32_t *am, const int32_t *ae, const uint32_t *bm, const int32_t *be,
             uint32_t *mm, int32_t *me, uint32_t *sm, int32_t *se, uint32_t *post) {
    size_t i;
    for (i = 0; i < n; i++) {
        bfp a, b, m, s;
        a.m = am[i]; a.e = ae[i]; b.m = bm[i]; b.e = be[i];
        m = bmul(a, b); s = badd(a, b);
        mm[i] = m.m; me[i] = m.e; sm[i] = s.m; se[i] = s.e;
        post[i] = bpost(a, b);
    }
}
void f32_ops(size_t n, const float *a, const float *b, float *mul, float *add, float *div) {
    size_t i;
    for (i = 0; i < n; i++) { mul[i] = a[i] * b[i]; add[i] = a[i] + b[i]; div[i] = a[i] >= b[i] ? 1.0f : a[i] / b[i]; }   /* posteriors clamped to ONE */
}
"""


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler (gcc/cc) on PATH")
    d = tmp_path_factory.mktemp("ops")
    src, so = d / "ops.c", d / "ops.so"
    src.write_text(C_SOURCE)
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off",
                    "-shared", "-fPIC", str(src), "-o", str(so)], check=True, capture_output=True)
    return ctypes.CDLL(str(so))


def ptr(a):
    return a.ctypes.data_as(ctypes.c_void_p)


@pytest.mark.parametrize("name", ["q15", "q31", "q31@30", "q15@14", "q31@20"])
def test_q_ops_match_c(lib, name):
    t = get_target(name)
    rng = np.random.default_rng(t.frac_bits)
    n = 20_000
    a = rng.integers(0, 1 << t.word_bits, size=n, dtype=np.uint64).astype(np.uint32)
    b = rng.integers(0, 1 << t.word_bits, size=n, dtype=np.uint64).astype(np.uint32)
    b[:50] = 0
    out = [np.zeros(n, dtype=np.uint32) for _ in range(3)]
    lib.q_ops(ctypes.c_size_t(n), ptr(a), ptr(b), t.frac_bits, t.word_bits, *map(ptr, out))
    A, B = a.astype(np.uint64), b.astype(np.uint64)
    assert np.array_equal(t.vmul(A, B), out[0])
    assert np.array_equal(t.vadd(A, B), out[1])
    assert np.array_equal(t.vposterior(A, B)[0], out[2])
    assert [t.mul(int(x), int(y)) for x, y in zip(a[:500], b[:500])] == out[0][:500].tolist()
    assert [t.posterior(int(x), int(y))[0] for x, y in zip(a[:500], b[:500])] == out[2][:500].tolist()


def test_bfp_ops_match_c(lib):
    t = get_target("bfp32")
    rng = np.random.default_rng(9)
    n = 20_000
    am = rng.integers(1 << 31, 1 << 32, size=n, dtype=np.uint64)
    bm = rng.integers(1 << 31, 1 << 32, size=n, dtype=np.uint64)
    am[::11] = 0
    bm[::13] = 0
    am[1::17] = 1 << 31
    bm[2::19] = (1 << 32) - 1
    ae = rng.integers(-150, 3, size=n).astype(np.int64)
    be = ae + rng.integers(-70, 70, size=n)
    ae[am == 0] = 0
    be[bm == 0] = 0
    outs = [np.zeros(n, dtype=np.uint32), np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.uint32),
            np.zeros(n, dtype=np.int32), np.zeros(n, dtype=np.uint32)]
    lib.bfp_ops(ctypes.c_size_t(n), ptr(am.astype(np.uint32)), ptr(ae.astype(np.int32)), ptr(bm.astype(np.uint32)),
                ptr(be.astype(np.int32)), *map(ptr, outs))
    m, e = t.vmul((am, ae), (bm, be))
    assert np.array_equal(m, outs[0]) and np.array_equal(e, outs[1])
    s, se = t.vadd((am, ae), (bm, be))
    assert np.array_equal(s, outs[2]) and np.array_equal(se, outs[3])
    assert np.array_equal(t.vposterior((am, ae), (bm, be))[0], outs[4])
    pairs = list(zip(am[:400].tolist(), ae[:400].tolist(), bm[:400].tolist(), be[:400].tolist()))
    assert [t.add((x, y), (z, w)) for x, y, z, w in pairs] == list(zip(outs[2][:400].tolist(), outs[3][:400].tolist()))


def test_float32_ops_match_c(lib):
    t = get_target("float32")
    rng = np.random.default_rng(4)
    n = 20_000
    a = (rng.random(n) ** 8).astype(np.float32)
    b = (rng.random(n) ** 8 + 1e-30).astype(np.float32)
    outs = [np.zeros(n, dtype=np.float32) for _ in range(3)]
    lib.f32_ops(ctypes.c_size_t(n), ptr(a), ptr(b), *map(ptr, outs))
    assert np.array_equal(t.vmul(a, b), outs[0])
    assert np.array_equal(t.vadd(a, b), outs[1])
    assert np.array_equal(t.vposterior(a, b)[0], outs[2])
