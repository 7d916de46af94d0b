"""Realtime quality counters (pure): stale commands per agent and the steps' lateness, against
hand-worked cases."""
import numpy as np
import pytest

from sim_world.realtime_quality import RealtimeQuality

P = 20_000_000  # a 50 Hz control period [ns]


def test_a_command_older_than_one_period_is_stale_and_a_missing_one_too():
    q = RealtimeQuality(3, P)
    # Step k = 2 (t = 40 ms): agent 0 answered this step, agent 1 the step before (one
    # period old: on time for a zero-order hold), agent 2 two steps before; agent 1 is alive.
    q.step(2 * P, 0.001, {0: 2 * P, 1: 1 * P, 2: 0}, {0, 1, 2})
    assert q.stale.tolist() == [0, 0, 1]
    # Step 3: agent 1 sent nothing new (now two periods old), agent 2 is lost (not counted),
    # agent 0 has never been heard of in this map: stale.
    q.step(3 * P, 0.004, {1: 1 * P, 2: 0}, {0, 1})
    assert q.stale.tolist() == [1, 1, 1]
    assert q.stale_total() == 3


def test_lateness_percentiles_of_known_samples():
    q = RealtimeQuality(1, P)
    for ms in np.random.default_rng(3).permutation(np.arange(1, 101)):  # 1 .. 100 ms late
        q.step(0, ms * 1e-3, {0: 0}, {0})
    p50, p99, mx = q.lateness_stats()
    # Linear interpolation between order statistics: the median of 1..100 is 50.5, the 99th
    # percentile lies at rank 0.99 x 99 = 98.01 (0-based), 99 + 0.01.
    assert p50 == pytest.approx(0.0505)
    assert p99 == pytest.approx(0.09901)
    assert mx == pytest.approx(0.1)
    early = RealtimeQuality(1, P)
    early.step(0, -0.002, {0: 0}, {0})  # a step taken before its tick counts as on time
    assert early.lateness_stats() == (0.0, 0.0, 0.0)
