"""The world's side of the protocols (pure, no DDS): due, answered, stale, lost and rejoin,
worked by hand."""
import numpy as np

from sim_world.world_protocol import WorldProtocol

T = 20_000_000  # one 50 Hz step [ns]


def book(alive=(0, 1, 2), divider=5) -> WorldProtocol:
    return WorldProtocol(set(alive), divider)


def test_a_step_is_answered_by_the_command_of_its_stamp_and_at_a_radio_step_the_nozzle_too():
    w = book()
    assert w.is_radio(0) and not w.is_radio(3) and w.is_radio(5)
    for i in (0, 1, 2):
        w.command(i, 3 * T, np.array([1.0, 0.0]), 0.0)
    assert w.all_answered(3 * T, radio=False)
    # A radio step needs the nozzle state of its own stamp as well.
    for i in (0, 1, 2):
        w.command(i, 5 * T, np.zeros(2), 0.0)
    w.spray(0, 5 * T, True)
    w.spray(1, 4 * T, True)  # an older nozzle state does not answer step 5
    assert w.unanswered(5 * T, radio=True) == [1, 2]
    w.spray(1, 5 * T, False)
    w.spray(2, 5 * T, True)
    assert w.all_answered(5 * T, radio=True)
    commands, sprays = w.step_inputs(5 * T, radio=True)
    assert sorted(commands) == [0, 1, 2] and sprays == {0, 2}
    assert w.step_inputs(5 * T, radio=False)[1] is None  # between radio steps nozzles hold


def test_a_stale_command_does_not_answer_and_does_not_fly_in_lockstep():
    w = book()
    w.command(0, 6 * T, np.array([2.0, 2.0]), 0.0)
    w.command(1, 7 * T, np.array([3.0, 3.0]), 0.0)
    assert w.unanswered(7 * T, radio=False) == [0, 2]
    # Realtime flies the newest of each, whatever its stamp.
    newest, _ = w.newest_inputs()
    assert sorted(newest) == [0, 1] and w.command_stamps() == {0: 6 * T, 1: 7 * T}
    commands, _ = w.step_inputs(7 * T, radio=False)
    assert list(commands) == [1]


def test_a_message_sent_again_is_dropped_and_never_hides_the_one_that_is_due():
    """Issue 27: a replay copied off the wire (an older stamp) or a duplicate (the same
    stamp) is dropped and counted; the step takes the message of its own stamp."""
    w = book(alive=(3,))
    w.command(3, 4 * T, np.array([1.0, 0.0]), 0.0)
    w.spray(3, 5 * T, True)
    w.command(3, 5 * T, np.array([0.5, 0.5]), 1.0)
    for _ in range(100):  # the replay lands between the spray and the command, fast
        assert w.spray(3, 5 * T, False) == 'dropped'
        assert w.command(3, 4 * T, np.array([9.0, 9.0]), 50.0) == 'dropped'
    assert w.dropped == {'command': 100, 'spray': 100}
    assert w.all_answered(5 * T, radio=True)
    commands, sprays = w.step_inputs(5 * T, radio=True)
    np.testing.assert_array_equal(commands[3], [0.5, 0.5])
    assert sprays == {3}
    # A replay does not count as hearing the agent (it would keep a dead one alive).
    assert w.heard_wall[3] == 1.0
    # Nor does a replayed command of a lost agent bring it back.
    w.lose({3})
    assert w.command(3, 5 * T, np.zeros(2), 60.0) == 'dropped' and w.alive == set()
    assert w.command(3, 6 * T, np.zeros(2), 61.0) == 'rejoined' and w.alive == {3}


def test_a_lost_agent_is_not_waited_for_and_rejoins_with_its_next_command():
    w = book()
    assert w.lose({2, 1}) == [1, 2]
    assert w.alive == {0}
    w.command(0, T, np.zeros(2), 0.0)
    assert w.all_answered(T, radio=False)  # lost agents hold nobody
    assert w.command(2, 2 * T, np.zeros(2), 0.0) == 'rejoined'  # back: commanded again
    assert w.command(2, 3 * T, np.zeros(2), 0.0) == 'booked'
    assert w.alive == {0, 2}


def test_realtime_silence_counts_from_the_last_command_or_the_start():
    w = book()
    w.command(0, T, np.zeros(2), 100.0)
    w.command(1, T, np.zeros(2), 108.0)
    # Start at 99 s, timeout 5 s, now 110 s: agent 0 silent 10 s, agent 1 2 s, agent 2 never
    # heard since the start 11 s ago.
    assert w.silent(110.0, 99.0, 5.0) == {0, 2}
    w.lose({0, 2})
    assert w.silent(110.0, 99.0, 5.0) == set()  # the lost are not silent again


def test_all_answered_kept_as_answers_come_agrees_with_counting_afresh():
    """The O(1) answer the world asks at every wake-up equals recounting the live agents,
    through random bookings, replays, losses and rejoins (a property over 2000 events)."""
    rng = np.random.default_rng(3)
    p = WorldProtocol(alive=set(range(6)), divider=5)
    k = 0
    for _ in range(2000):
        t = k * 20_000_000
        radio = p.is_radio(k)
        e = rng.integers(0, 10)
        i = int(rng.integers(0, 6))
        stamp = t - 20_000_000 * int(rng.random() < 0.2)  # due, or the last step's again
        if e < 4:
            p.command(i, stamp, np.zeros(2), 0.0)
        elif e < 7:
            p.spray(i, stamp, bool(rng.integers(0, 2)))
        elif e == 7 and len(p.alive) > 1:
            p.lose({i})
        assert p.all_answered(t, radio) == (not p.unanswered(t, radio))
        if p.all_answered(t, radio):
            p.step_inputs(t, radio)
            k += 1
    assert k > 20  # the walk moved on many steps


def test_the_world_waits_longer_before_sending_again_when_every_step_is_slow():
    from sim_world.world_protocol import SendAgainDelay
    d = SendAgainDelay(1.0, window=3, factor=2.0)
    assert d.delay() == 1.0  # the first step: nothing measured yet
    d.step_took(0.01)
    assert d.delay() == 1.0  # fast steps keep the base
    d.step_took(1.3)
    assert d.delay() == 2.6  # a slow step: twice the slowest recent one
    for _ in range(3):
        d.step_took(0.2)
    assert d.delay() == 1.0  # the slow step has left the window
