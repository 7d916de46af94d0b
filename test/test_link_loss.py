"""Gilbert-Elliott burst loss (uav_agent/link_loss.py) against the chain's known statistics:
the stationary loss pi_G h_G + pi_B h_B and geometric sojourns with the configured means."""
from __future__ import annotations

import numpy as np
import pytest

from uav_agent.link_loss import GilbertElliott, LinkLoss, RadioLoss, unit_hash
from uav_agent.lockstep import LockstepBook
from uav_agent.radio import BeaconBounds, BeaconFields, RadioIntake


def losses(model: GilbertElliott, n: int, receiver: int = 0, sender: int = 1) -> np.ndarray:
    link = LinkLoss(model, receiver)
    return np.array([link.lost(sender, m) for m in range(n)])


def runs(x: np.ndarray, value: bool) -> np.ndarray:
    """Lengths of the maximal runs of value in x."""
    edges = np.flatnonzero(np.diff(np.concatenate(([False], x == value, [False])).astype(int)))
    return edges[1::2] - edges[::2]


def test_the_long_run_loss_is_the_chains_stationary_loss():
    m = GilbertElliott(good_periods=20.0, bad_periods=5.0, loss_good=0.05, loss_bad=0.8)
    # pi_B = (1/20) / (1/20 + 1/5) = 0.2, so 0.8 * 0.05 + 0.2 * 0.8 = 0.2
    assert m.stationary_loss() == pytest.approx(0.2, rel=1e-12)
    assert losses(m, 100_000).mean() == pytest.approx(0.2, abs=0.012)


def test_bursts_and_gaps_are_geometric_with_the_configured_means():
    m = GilbertElliott(good_periods=20.0, bad_periods=5.0, loss_good=0.0, loss_bad=1.0)
    x = losses(m, 100_000)
    lost, heard = runs(x, True), runs(x, False)
    assert lost.mean() == pytest.approx(5.0, rel=0.05)
    assert heard.mean() == pytest.approx(20.0, rel=0.05)
    # Geometric: P(run >= k + 1 | run >= k) = 1 - 1/5 whatever k (no memory).
    for k in (1, 3, 6):
        assert (lost >= k + 1).sum() / (lost >= k).sum() == pytest.approx(0.8, abs=0.03)


def test_links_are_seeded_by_the_pair_and_independent():
    m = GilbertElliott(10.0, 3.0, 0.0, 1.0)
    a, b = losses(m, 20_000, 0, 1), losses(m, 20_000, 0, 1)
    assert np.array_equal(a, b)  # reproducible
    c, d = losses(m, 20_000, 0, 2), losses(m, 20_000, 1, 0)
    for other in (c, d):
        assert not np.array_equal(a, other)
        assert abs(np.corrcoef(a, other)[0, 1]) < 0.05


def test_durations_in_seconds_become_radio_periods_of_at_least_one():
    m = GilbertElliott.of_seconds(2.0, 0.5, 0.01, 0.9, radio_rate=10.0)
    assert (m.good_periods, m.bad_periods) == (20.0, 5.0)
    assert GilbertElliott.of_seconds(0.01, 0.01, 0, 1, 10.0).bad_periods == 1.0


def test_the_radio_intake_drops_by_link_and_keeps_no_link_for_ids_outside_the_run():
    ws = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
    intake = RadioIntake(0, 3, RadioLoss(0, 0.0, LinkLoss(GilbertElliott(1.0, 1e9, 0.0, 1.0), 0)),
                         BeaconBounds.of_workspace(ws, 100_000_000))
    book = LockstepBook(0, {0, 1, 2}, 10 ** 9)
    # good_periods = 1: the first beacon of a link is heard, the chain then stays bad.
    for k in range(4):
        got = intake.receive(BeaconFields(0, k * 100_000_000, 1, 5.0, 5.0, 0.0, 0.0, 0.1,
                                          False, False, 0.0, 0.0), book)
        assert (got.beacon is not None) == (k == 0)
    assert intake.dropped == 3
    intake.receive(BeaconFields(0, 0, 99, 5.0, 5.0, 0.0, 0.0, 0.1, False, False, 0.0, 0.0),
                   book)
    assert set(intake.loss.bursts.links) == {1}


def test_a_links_losses_do_not_depend_on_the_order_they_are_asked_in():
    """Tiles deliver a sender's beacons from several writers, so out of order: the loss of
    period m is a function of (receiver, sender, m) alone."""
    m = GilbertElliott(8.0, 3.0, 0.05, 0.9)
    want = losses(m, 3000)
    link = LinkLoss(m, 0)
    # Shuffled within windows of 8 periods, as tiles reorder; and a few far back (recomputed
    # from the start once beyond the chain's memory).
    rng = np.random.default_rng(5)
    order = np.concatenate([w + rng.permutation(8) for w in range(0, 3000, 8)])
    order = [int(k) for k in order if k < 3000] + [5, 700, 64]
    got = {k: link.lost(1, k) for k in order}
    assert [got[k] for k in range(3000)] == want.tolist()


def test_unit_hash_is_uniform_and_keyed():
    u = np.array([unit_hash(7, 3, k) for k in range(20_000)])
    assert 0.0 <= u.min() and u.max() < 1.0
    assert u.mean() == pytest.approx(0.5, abs=0.01)
    assert np.histogram(u, bins=10, range=(0, 1))[0].min() > 1800
    assert unit_hash(7, 3, 1) == unit_hash(7, 3, 1) != unit_hash(3, 7, 1)


def test_the_radio_study_runs_a_case_and_tabulates_it():
    """One tiny case of scripts/radio_study.sh: lossy beacons are fewer than N - 1 per radio
    step, the table names an unlimited radio 'unlimited'."""
    from swarm_mission.radio_study import radio_row, runs, table
    from swarm_mission.sweep import resolve

    def one_run(loss: str) -> dict:
        run = next(r for r in runs(4, 1.0, 1)
                   if r.labels == {'loss': loss, 'radio_range_m': 0.0, 'seed': 1})
        return {**run.labels, **radio_row(resolve(run), None)}
    lossy = one_run('Bernoulli 20 %')
    clean = one_run('none')
    assert clean['neighbours_heard'] == pytest.approx(3.0)
    # Bernoulli 20 %: 80 % of 3 peers, 2.4, over 4 agents x 3 peers x 10 radio steps = 120
    # independent draws (sd of the mean 3 sqrt(0.16 / 120) = 0.11): within 3 sd.
    assert abs(lossy['neighbours_heard'] - 2.4) < 0.35
    assert lossy['components_final'] == 1 and len(lossy['costs']) == len(lossy['metric_times'])
    text = table([clean, lossy])
    assert '| unlimited | none |' in text and '| unlimited | Bernoulli 20 % |' in text


def test_a_beacon_with_a_bad_acceleration_is_named_and_dropped_and_a_good_one_is_kept():
    """The beacon's modelled acceleration feeds the peers' safety filters: not finite, or
    beyond accel_limit, it is refused by name; within the bound it reaches the book."""
    ws = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
    intake = RadioIntake(0, 3, None, BeaconBounds.of_workspace(ws, 100_000_000, accel=5.0))
    book = LockstepBook(0, {0, 1, 2}, 10 ** 9)

    def heard(ax: float, ay: float, k: int):
        return intake.receive(BeaconFields(0, k * 100_000_000, 1, 5.0, 5.0, 0.0, 0.0, 0.1,
                                           False, False, 0.0, 0.0, 0, ax, ay), book)
    bad = heard(float('nan'), 0.0, 0)
    assert bad.beacon is None and 'acceleration (nan, 0.0) not finite' in bad.problem
    fast = heard(4.0, 3.5, 1)  # |a| = 5.32 m/s^2 > 5
    assert fast.beacon is None and 'exceeds accel_limit 5' in fast.problem
    ok = heard(3.0, -4.0, 2)  # |a| = 5 exactly: on the bound
    assert ok.problem is None
    np.testing.assert_array_equal(ok.beacon.acceleration, [3.0, -4.0])
