"""The report's time-series lookups against the scans they replaced, written out here."""
from types import SimpleNamespace

import numpy as np

from swarm_tools.report import radio_series
from swarm_tools.series import latest_at


def scan_latest(series, t):
    """The last entry at or before t by a scan from the start (what the report did)."""
    best = None
    for row in series:
        if row[0] > t + 1e-9:
            break
        best = row
    return best


def test_latest_at_is_the_last_entry_at_or_before_t():
    rng = np.random.default_rng(3)
    times = np.sort(np.round(rng.uniform(0.0, 50.0, 400), 1))  # ties: several per stamp
    series = [(float(t), k) for k, t in enumerate(times)]
    for t in [-1.0, 0.0, float(times[0]), 12.3, 12.3 + 5e-10, 25.0, float(times[-1]), 99.0,
              *rng.uniform(-1.0, 51.0, 200)]:
        assert latest_at(series, t) == scan_latest(series, t), t
    assert latest_at([], 3.0) is None
    assert latest_at(series, float(times[0]) - 1e-6) is None
    # Lists as JSON gives them (summary.json's belief_series), not only tuples.
    assert latest_at([[0.0, 1], [1.0, 2]], 0.5) == [0.0, 1]


def test_the_swarms_radio_counters_sum_each_agents_latest_at_every_status_stamp():
    rng = np.random.default_rng(4)
    agents = {}
    for i in range(5):
        times = sorted(set(np.round(rng.uniform(0.0, 10.0, 30), 1).tolist()))
        counts = np.cumsum(rng.integers(0, 9, (len(times), 3)), axis=0).tolist()
        agents[i] = SimpleNamespace(times=times, beacons=[tuple(c) for c in counts])
    got = radio_series(SimpleNamespace(agents=agents), list(agents))
    stamps = sorted({t for a in agents.values() for t in a.times})
    assert [row[0] for row in got] == stamps
    for t, *total in got:
        want = [0, 0, 0]
        for a in agents.values():
            seen = [c for s, c in zip(a.times, a.beacons) if s <= t]
            if seen:
                want = [w + c for w, c in zip(want, seen[-1])]
        assert total == want, t
