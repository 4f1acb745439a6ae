"""The line memory (pplc.line_memory): M1 against a hand computation, and M2's choice of tau."""

import numpy as np
import pytest

from pplc.line_memory import LineMemory, exponential_mean


def hand_m1(x, run, tau):
    out, m = [], None
    for i, (v, r) in enumerate(zip(x, run)):
        if i == 0 or r != run[i - 1]:
            m = v  # a run's first row starts the memory
        else:
            m = m + (v - m) / tau
        out.append(m)
    return np.array(out)


def test_m1_is_the_exponential_mean_restarted_on_each_run():
    rng = np.random.default_rng(0)
    x = rng.normal(20, 3, 500)
    run = np.repeat([0, 1, 3], [200, 150, 150])
    np.testing.assert_allclose(exponential_mean(x, run, 45.0), hand_m1(x, run, 45.0), rtol=1e-12)
    got = exponential_mean(x, run, 45.0)
    assert got[200] == x[200] and got[350] == x[350]


def test_step_continues_the_logs_memory():
    """What the env and the controller do row by row is what the logs' column holds."""
    rng = np.random.default_rng(1)
    cv = rng.normal(18, 4, 300)
    run = np.zeros(300, dtype=int)
    lm = LineMemory("cv", tau_s=60.0, mean=17.0, scale=3.5)
    logs = lm.over_logs(cv, run)
    m = float("nan")
    for t in range(300):
        m = lm.step(m, float(cv[t]))
        assert m == pytest.approx(logs[t], rel=1e-9, abs=1e-12)
    vec = lm.step(logs[:-1], cv[1:])  # vectorised, as the env steps a batch
    np.testing.assert_allclose(vec, logs[1:], rtol=1e-9)
    assert LineMemory.from_dict(lm.to_dict()) == lm


def test_m2_reads_the_time_constant_from_the_velocity():
    """Velocity made from the concentration's 180-s memory: M2 picks 180 among the candidates."""
    rng = np.random.default_rng(2)
    n = 20000
    cv = np.repeat(rng.uniform(5, 30, n // 150 + 1), 150)[:n] + rng.normal(0, 0.5, n)
    run = np.repeat(np.arange(4), n // 4)
    setpoint = cv / 2 + rng.normal(0, 0.3, n)
    velocity = 5.5 - 0.05 * exponential_mean(cv, run, 180.0) + rng.normal(0, 0.02, n)
    lm = LineMemory.fit("cv", cv, velocity, setpoint, run, mean=float(cv.mean()), scale=float(cv.std()))
    assert lm.tau_s == 180.0 and lm.channel == "cv"
    assert max(lm.r2.values()) == lm.r2["180"]


def test_bad_time_constant_is_refused():
    with pytest.raises(ValueError, match="tau_s"):
        LineMemory("cv", tau_s=0.5, mean=0.0, scale=1.0)
