"""The viewers' batching of statuses by stamp (swarm_tools.status_batch)."""
import pytest

pytestmark = pytest.mark.unit


def test_statuses_of_two_stamps_mixed_in_a_bag_are_drawn_once_per_stamp():
    """A bag's order is receive order: agent 0's status of 0.2 s before agent 1's of 0.1 s."""
    from types import SimpleNamespace

    from swarm_tools.status_batch import StatusBatcher

    def status(i, t):
        return SimpleNamespace(agent_id=i, header=SimpleNamespace(
            stamp=SimpleNamespace(sec=int(t), nanosec=int(round((t % 1) * 1e9)))))

    class Drawn(StatusBatcher):
        def __init__(self, expected):
            super().__init__(expected)
            self.drawn = []

        def flush_statuses(self):
            t, ids, _ = self.batch()
            self.drawn.append((t, ids))

    for expected in (0, 2):
        d = Drawn(expected)
        for i, t in ((0, 0.1), (0, 0.2), (1, 0.1), (1, 0.2), (0, 0.3), (1, 0.3), (0, 0.4)):
            d.on_status(status(i, t))
        d.flush_all()
        assert d.drawn == [(0.1, [0, 1]), (0.2, [0, 1]), (0.3, [0, 1]), (0.4, [0])]


def test_a_status_of_a_stamp_already_drawn_is_left_out_not_drawn_again():
    """One agent's status of 0.1 s lands after the window closed 0.1 s without it (a transport
    resend): drawing it would add a second, partial frame at 0.1 s (a CI run's Foxglove file
    had 42 frames for 41 stamps)."""
    from types import SimpleNamespace

    from swarm_tools.status_batch import WINDOW, StatusBatcher

    def status(i, k):
        return SimpleNamespace(agent_id=i, header=SimpleNamespace(
            stamp=SimpleNamespace(sec=0, nanosec=k * 100_000_000)))

    frames = []

    class Drawn(StatusBatcher):
        def flush_statuses(self):
            t, ids, _ = self.batch()
            frames.append((t, ids))

    d = Drawn(2)
    d.on_status(status(0, 1))
    for k in range(2, WINDOW + 3):  # agent 0 runs WINDOW stamps ahead; 0.1 s closes
        d.on_status(status(0, k))
    d.on_status(status(1, 1))  # agent 1's of 0.1 s, late
    d.flush_all()
    stamps = [t for t, _ in frames]
    assert stamps == sorted(set(stamps)) and stamps[0] == 0.1 and frames[0][1] == [0]
    assert d.late == 1
