"""pplc.mic against minepy (the reference): same MIC, to 1e-9, on random and adversarial data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pplc import mic as micmod
from pplc.mic import characteristic_matrix, mic, mic_many

minepy = pytest.importorskip("minepy")

TOL = 1e-9


def ref_mine(x, y, alpha=0.6, c=15):
    m = minepy.MINE(alpha=alpha, c=c, est="mic_approx")
    m.compute_score(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    return m


def ref_mic(x, y, alpha=0.6, c=15) -> float:
    return ref_mine(x, y, alpha, c).mic()


def check(x, y, alpha=0.6, c=15):
    got, want = mic(x, y, alpha=alpha, c=c), ref_mic(x, y, alpha=alpha, c=c)
    assert abs(got - want) <= TOL, (got, want, len(x))


# ---------------------------------------------------------------- data strategies
sizes = st.integers(min_value=4, max_value=300)
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False, width=64)


@st.composite
def float_pairs(draw, max_n=300):
    n = draw(st.integers(4, max_n))
    x = draw(st.lists(finite, min_size=n, max_size=n))
    y = draw(st.lists(finite, min_size=n, max_size=n))
    return np.array(x), np.array(y)


@st.composite
def seeded(draw, max_n=600):
    """Numpy-generated data of several kinds (faster to draw than element-wise lists)."""
    n = draw(st.integers(4, max_n))
    seed = draw(st.integers(0, 2**32 - 1))
    kind_x = draw(st.sampled_from(["normal", "ints", "round", "runs", "const", "smooth", "flag"]))
    kind_y = draw(st.sampled_from(["normal", "ints", "round", "runs", "const", "func", "flag"]))
    rng = np.random.default_rng(seed)
    levels = draw(st.integers(1, 8))

    def make(kind, other=None):
        if kind == "normal":
            return rng.normal(size=n)
        if kind == "ints":  # many ties
            return rng.integers(0, levels, n).astype(float)
        if kind == "round":  # heavy quantisation
            return np.round(rng.normal(size=n) * levels, 0) / levels
        if kind == "runs":  # constant stretches
            lens = rng.integers(1, max(2, n // levels), n)
            vals = rng.normal(size=n)
            return np.repeat(vals, lens)[:n]
        if kind == "const":
            return np.full(n, float(rng.integers(-3, 3)))
        if kind == "smooth":
            t = np.arange(n)
            return np.sin(t / (3 + levels)) + 0.01 * t
        if kind == "flag":
            return (rng.random(n) < 0.1 * levels).astype(float)
        if kind == "func":  # related to x non-linearly, with noise and ties in x
            return np.cos(2 * other) + rng.normal(size=n) * 0.1 * levels
        raise AssertionError(kind)

    x = make(kind_x)
    y = make(kind_y, other=x)
    return x, y


# ---------------------------------------------------------------- hypothesis comparisons
@settings(deadline=None, max_examples=100, suppress_health_check=[HealthCheck.too_slow])
@given(float_pairs(max_n=200))
def test_random_floats(xy):
    check(*xy)


@settings(deadline=None, max_examples=400)
@given(seeded())
def test_adversarial_kinds(xy):
    check(*xy)


@settings(deadline=None, max_examples=200)
@given(
    st.integers(4, 10).flatmap(
        lambda n: st.tuples(
            st.lists(st.integers(-2, 2).map(float), min_size=n, max_size=n),
            st.lists(st.sampled_from([0.0, -0.0, 1.0, 1e-300, -5.5, 7.0]), min_size=n, max_size=n),
        )
    )
)
def test_tiny_n_with_ties(xy):
    check(np.array(xy[0]), np.array(xy[1]))
    check(np.array(xy[1]), np.array(xy[0]))


@settings(deadline=None, max_examples=80)
@given(
    seeded(max_n=300),
    st.sampled_from([0.2, 0.35, 0.5, 0.75, 0.9, 1.0, 4.0, 9.0, 30.5]),
    st.sampled_from([0.5, 1, 2.5, 5, 15, 40]),
)
def test_other_alpha_c(xy, alpha, c):
    check(*xy, alpha=alpha, c=c)


@settings(deadline=None, max_examples=12)
@given(seeded(max_n=2000).filter(lambda xy: len(xy[0]) > 600))
def test_medium_n(xy):
    check(*xy)


# ---------------------------------------------------------------- fixed cases
def test_fixed_medium_case():
    rng = np.random.default_rng(42)
    n = 8000
    t = np.arange(n)
    x = np.sin(2 * np.pi * t / 900) + 0.3 * rng.normal(size=n)
    y = x**2 + 0.2 * rng.normal(size=n)
    yq = np.round(y * 4) / 4  # quantised target: many ties
    check(x, y)
    check(x, yq, alpha=0.6, c=15)


def test_characteristic_matrix_matches_minepy():
    rng = np.random.default_rng(3)
    for n, alpha, c in [(150, 0.6, 15), (500, 0.5, 5), (60, 9.0, 2)]:
        x = np.round(rng.normal(size=n), 1)
        y = np.abs(x) + rng.normal(size=n) * 0.2
        M = characteristic_matrix(x, y, alpha=alpha, c=c)
        ref = ref_mine(x, y, alpha, c).get_score()
        assert M.shape[0] == len(ref)
        for i, row in enumerate(ref):
            np.testing.assert_allclose(M[i, : len(row)], row, rtol=0, atol=TOL)
            assert np.isnan(M[i, len(row) :]).all()


def test_constant_inputs():
    n = 50
    z = np.zeros(n)
    v = np.linspace(0, 1, n)
    for x, y in [(z, v), (v, z), (z, z + 3)]:
        check(x, y)
        assert mic(x, y) == 0.0


def test_infinite_values_are_ranked_like_minepy():
    rng = np.random.default_rng(5)
    n = 300
    x = rng.normal(size=n)
    y = np.round(rng.normal(size=n), 1)
    x[rng.random(n) < 0.1] = np.inf
    x[rng.random(n) < 0.1] = -np.inf
    y[rng.random(n) < 0.05] = np.inf
    check(x, y)
    check(y, x)


def test_known_values():
    x = np.linspace(0, 1, 1000)
    assert abs(mic(x, x) - 1.0) < 1e-12
    assert abs(mic(x, np.sin(8 * np.pi * x)) - ref_mic(x, np.sin(8 * np.pi * x))) <= TOL


def test_integer_and_list_inputs():
    x = list(range(40))
    y = [v % 7 for v in x]
    check(np.array(x, float), np.array(y, float))
    assert mic(x, y) == mic(np.array(x, float), np.array(y, float))


# ---------------------------------------------------------------- mic_many
def test_mic_many_matches_mic_and_is_job_invariant():
    rng = np.random.default_rng(7)
    n = 700
    y = rng.normal(size=n)
    X = np.column_stack(
        [
            y**2 + rng.normal(size=n) * 0.1,
            rng.normal(size=n),
            np.round(y * 2),
            np.zeros(n),
            np.sin(np.arange(n) / 10),
            (y > 0).astype(float),
        ]
    )
    single = np.array([mic(X[:, j], y) for j in range(X.shape[1])])
    calls = []
    serial = mic_many(X, y, progress=lambda d, t: calls.append((d, t)))
    threaded = mic_many(X, y, n_jobs=2)
    threaded_all = mic_many(X, y, n_jobs=-1)
    np.testing.assert_array_equal(serial, single)
    np.testing.assert_array_equal(threaded, single)
    np.testing.assert_array_equal(threaded_all, single)
    assert calls == [(j + 1, X.shape[1]) for j in range(X.shape[1])]
    assert serial.shape == (X.shape[1],)
    np.testing.assert_allclose(single[:3], [ref_mic(X[:, j], y) for j in range(3)], rtol=0, atol=TOL)


def test_mic_many_progress_threaded():
    rng = np.random.default_rng(8)
    y = rng.normal(size=200)
    X = rng.normal(size=(200, 5))
    calls = []
    out = mic_many(X, y, n_jobs=2, progress=lambda d, t: calls.append((d, t)))
    assert out.shape == (5,)
    assert sorted(calls) == [(j, 5) for j in range(1, 6)]


# ---------------------------------------------------------------- errors
def test_errors():
    good = np.arange(10.0)
    with pytest.raises(ValueError, match="NaN"):
        mic(np.r_[good[:-1], np.nan], good)
    with pytest.raises(ValueError, match="NaN"):
        mic(good, np.r_[np.nan, good[1:]])
    with pytest.raises(ValueError, match="length"):
        mic(good, good[:-1])
    with pytest.raises(ValueError, match="at least 4"):
        mic(good[:3], good[:3])
    with pytest.raises(ValueError, match="alpha"):
        mic(good, good, alpha=2.0)
    with pytest.raises(ValueError, match="c must"):
        mic(good, good, c=0)
    with pytest.raises(ValueError, match="NaN"):
        mic_many(np.column_stack([good, np.r_[np.nan, good[1:]]]), good)
    with pytest.raises(ValueError, match="length"):
        mic_many(np.ones((9, 2)), good)


# ---------------------------------------------------------------- building blocks
def test_exact_integer_division():
    """_qdiv (FMA-corrected reciprocal) equals IEEE division bit for bit on integer operands."""
    qdiv = micmod._qdiv
    for b in [*range(1, 300), 4515, 43200, 172800, 2**20 + 1, 2**33 - 1]:
        rb = 1.0 / b
        a = np.unique(np.r_[np.arange(min(b, 300) + 1), np.linspace(0, b, 200).astype(np.int64)])
        for av in a:
            q = qdiv(float(av), float(b), rb)
            assert q == av / b and math.copysign(1, q) == math.copysign(1, av / b), (av, b)
    rng = np.random.default_rng(0)
    bs = rng.integers(1, 2**40, 3000)
    for b in bs:
        av = int(rng.integers(0, b + 1))
        assert qdiv(float(av), float(b), 1.0 / float(b)) == av / float(b)


def test_log_table_is_libm_log():
    t = micmod._logs_upto(5000)
    assert t[0] == 0.0
    assert all(t[k] == math.log(k) for k in range(1, 5001))
