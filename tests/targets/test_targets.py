"""Targets: conversions and each op's exact integer semantics against exact rationals (the oracle), scalar
versus vectorised forms, and the bfp32 normalisation invariants (hypothesis)."""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iswhm_dsl.targets.base import round_half_up
from iswhm_dsl.targets.bfp32 import BfpTarget
from iswhm_dsl.targets.float32 import Float32Target
from iswhm_dsl.targets.q import FixedTarget
from iswhm_dsl.targets.registry import get_target

Q = [get_target(n) for n in ("q15", "q31", "q31@30", "q15@12")]
BFP = BfpTarget()
F32 = Float32Target()
M31, M32 = 1 << 31, 1 << 32

fractions01 = st.fractions(min_value=0, max_value=1, max_denominator=10 ** 6)
mantissa = st.integers(min_value=M31, max_value=M32 - 1)
exponent = st.integers(min_value=-200, max_value=10)


def normalised(x) -> bool:
    m, _ = x
    return m == 0 or M31 <= m < M32


def test_names_and_parameters():
    assert get_target("q15").frac_bits == 15 and get_target("q15").word_bits == 16
    assert get_target("q31").frac_bits == 31 and get_target("q31").word_bits == 32
    assert get_target("q31@30").name == "q31@30" and get_target("q31@30").frac_bits == 30
    assert get_target("bfp32").one == (M31, -31)
    for bad in ("q16", "q15@16", "q31@0", "bfp32@3", "q15@x"):
        with pytest.raises(ValueError):
            get_target(bad)


def test_round_half_up_ties_away_from_zero():
    assert round_half_up(Fraction(1, 2)) == 1
    assert round_half_up(Fraction(3, 2)) == 2
    assert round_half_up(Fraction(5, 2)) == 3
    assert round_half_up(Fraction(7, 3)) == 2


@given(fractions01)
def test_fixed_conversion_is_round_to_nearest(x):
    for t in Q:
        raw = t.from_fraction(x)
        err = abs(t.to_fraction(raw) - x)
        assert err <= t.lsb / 2
        # nearest: neither neighbour is closer
        assert all(abs(t.to_fraction(r) - x) >= err for r in (raw - 1, raw + 1) if r >= 0)


@given(st.integers(0, 2 ** 16 - 1), st.integers(0, 2 ** 16 - 1))
def test_q15_mul_within_half_lsb_and_add_exact(a, b):
    t = Q[0]
    exact = t.to_fraction(a) * t.to_fraction(b)
    r = t.mul(a, b)
    if exact < 2:          # inside the word
        assert abs(t.to_fraction(r) - exact) <= t.lsb / 2
    if a + b < 2 ** 16:
        assert t.to_fraction(t.add(a, b)) == t.to_fraction(a) + t.to_fraction(b)


@given(st.integers(0, 2 ** 32 - 1), st.integers(1, 2 ** 32 - 1))
def test_q31_posterior_division_within_half_lsb(d, f):
    t = Q[1]
    q, flag = t.posterior(d, f, floor_raw=1 << 20)
    assert flag == (f < 1 << 20)
    exact = Fraction(d, f)
    if exact <= 1:
        assert abs(t.to_fraction(q) - exact) <= t.lsb / 2
    else:
        assert q == 1 << 31


def test_q_vectors_equal_scalars():
    rng = np.random.default_rng(1)
    for t in Q:
        a = rng.integers(0, 1 << t.word_bits, size=500, dtype=np.uint64)
        b = rng.integers(0, 1 << t.word_bits, size=500, dtype=np.uint64)
        f = np.maximum(b, 1)
        assert t.vmul(a, b).tolist() == [t.mul(int(x), int(y)) for x, y in zip(a, b)]
        assert t.vadd(a, b).tolist() == [t.add(int(x), int(y)) for x, y in zip(a, b)]
        q, flag = t.vposterior(a, f, 12345)
        want = [t.posterior(int(x), int(y), 12345) for x, y in zip(a, f)]
        assert q.tolist() == [w[0] for w in want] and flag.tolist() == [w[1] for w in want]


@given(fractions01)
def test_float32_conversion_is_correctly_rounded(x):
    r = F32.from_fraction(x)
    err = abs(F32.to_fraction(r) - x)
    for nb in (np.nextafter(r, np.float32(0)), np.nextafter(r, np.float32(2))):
        assert abs(F32.to_fraction(nb) - x) >= err


unit_floats = st.floats(min_value=2.0 ** -100, max_value=1.0, width=32)


@given(unit_floats, unit_floats)
def test_float32_ops_relative_error_at_most_u(a, b):
    a, b = np.float32(a), np.float32(b)
    for got, exact in ((F32.mul(a, b), Fraction(float(a)) * Fraction(float(b))),
                       (F32.add(a, b), Fraction(float(a)) + Fraction(float(b)))):
        if exact >= Fraction(2) ** -126:
            assert abs(Fraction(float(got)) - exact) <= F32.unit_roundoff * exact


@settings(max_examples=300)
@given(fractions01)
def test_bfp_conversion_normalised_and_within_2_pow_minus_32(x):
    r = BFP.from_fraction(x)
    assert normalised(r)
    assert abs(BFP.to_fraction(r) - x) <= Fraction(1, 1 << 32) * x


@settings(max_examples=400)
@given(st.one_of(st.just(0), mantissa), exponent, st.one_of(st.just(0), mantissa), exponent)
def test_bfp_ops_normalised_and_relative_rounding(ma, ea, mb, eb):
    a = (ma, ea if ma else 0)
    b = (mb, eb if mb else 0)
    va, vb = BFP.to_fraction(a), BFP.to_fraction(b)
    m = BFP.mul(a, b)
    s = BFP.add(a, b)
    assert normalised(m) and normalised(s)
    assert abs(BFP.to_fraction(m) - va * vb) <= BFP.unit_roundoff * va * vb
    assert abs(BFP.to_fraction(s) - (va + vb)) <= BFP.unit_roundoff_add * (va + vb)
    if ma == 0 or mb == 0:
        assert BFP.to_fraction(s) == va + vb          # zero passes the other through
        assert m == (0, 0)


@settings(max_examples=300)
@given(mantissa, st.integers(-80, 0), mantissa, st.integers(-80, 0))
def test_bfp_posterior_within_bound(md, ed, mf, ef):
    d, f = (md, ed), (mf, ef)
    q, flag = BFP.posterior(d, f)
    assert not flag and 0 <= q <= M31
    exact = BFP.to_fraction(d) / BFP.to_fraction(f)
    if exact <= 1:
        assert abs(BFP.posterior_to_fraction(q) - exact) <= exact * Fraction(1, 1 << 31) + Fraction(1, 1 << 32)
    else:
        assert q == M31


def test_bfp_vectors_equal_scalars():
    rng = np.random.default_rng(2)
    n = 400
    ma = rng.integers(M31, M32, size=n, dtype=np.uint64)
    mb = rng.integers(M31, M32, size=n, dtype=np.uint64)
    ma[::7] = 0
    mb[::5] = 0
    ea = rng.integers(-120, 5, size=n).astype(np.int64)
    eb = rng.integers(-120, 5, size=n).astype(np.int64)
    ea[ma == 0] = 0
    eb[mb == 0] = 0
    a, b = (ma, ea), (mb, eb)
    pairs = [((int(x), int(y)), (int(z), int(w))) for x, y, z, w in zip(ma, ea, mb, eb)]
    for vop, op in ((BFP.vmul, BFP.mul), (BFP.vadd, BFP.add)):
        m, e = vop(a, b)
        assert list(zip(m.tolist(), e.tolist())) == [op(x, y) for x, y in pairs]
    q, flag = BFP.vposterior(a, b)
    want = [BFP.posterior(x, y) for x, y in pairs]
    assert q.tolist() == [w[0] for w in want] and flag.tolist() == [w[1] for w in want]


def test_float32_vectors_equal_scalars():
    rng = np.random.default_rng(3)
    a = rng.random(300).astype(np.float32)
    b = rng.random(300).astype(np.float32)
    assert F32.vmul(a, b).tolist() == [float(F32.mul(x, y)) for x, y in zip(a, b)]
    assert F32.vadd(a, b).tolist() == [float(F32.add(x, y)) for x, y in zip(a, b)]


def test_fixed_target_rejects_bad_frac_bits():
    with pytest.raises(ValueError):
        FixedTarget(word_bits=16, frac_bits=16, base="q15")
