"""Burst loss on the radio: a Gilbert-Elliott channel per directed link. Pure.

Real radios lose beacons in bursts (fading, occlusion), not one by one: Gilbert (1960) and
Elliott (1963) model a link as a two-state Markov chain, good and bad, each with its own loss
probability. Here the chain of link sender -> receiver steps once per radio period, drawn from a hash of
(receiver, sender, period), so a lossy run is reproducible and lockstep equals the reference.
`radio_drop_fraction` stays the Bernoulli case (one state).
"""
from __future__ import annotations

from dataclasses import dataclass

from uav_agent.config import AgentConfig


@dataclass(frozen=True)
class GilbertElliott:
    """Mean sojourns in the good and bad states [radio periods] and the loss probability in
    each [1]."""

    good_periods: float
    bad_periods: float
    loss_good: float = 0.0
    loss_bad: float = 1.0

    @property
    def p_good_to_bad(self) -> float:
        return 1.0 / self.good_periods

    @property
    def p_bad_to_good(self) -> float:
        return 1.0 / self.bad_periods

    def stationary_loss(self) -> float:
        """Long-run fraction of beacons lost [1]: pi_G h_G + pi_B h_B."""
        pb = self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)
        return (1.0 - pb) * self.loss_good + pb * self.loss_bad

    @classmethod
    def of_seconds(cls, good_s: float, bad_s: float, loss_good: float, loss_bad: float,
                   radio_rate: float) -> 'GilbertElliott':
        """From mean durations [s] at radio_rate [Hz]; a sojourn is at least one period."""
        return cls(max(1.0, good_s * radio_rate), max(1.0, bad_s * radio_rate), loss_good,
                   loss_bad)


_M64 = (1 << 64) - 1


def _splitmix(z: int) -> int:
    z = (z + 0x9E3779B97F4A7C15) & _M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M64
    return z ^ (z >> 31)


def unit_hash(*keys: int) -> float:
    """A uniform number in [0, 1) from integer keys (SplitMix64, Steele, Lea, Flood 2014):
    the same in every process and for any order of asking, which a seeded stream is not."""
    h = 0
    for k in keys:
        h = _splitmix(h ^ (k & _M64))
    return (h >> 11) * (1.0 / (1 << 53))


class LinkLoss:
    """The Gilbert-Elliott chains of every link into one receiver, stepped once per radio
    period (m = stamp / radio period) and drawn from unit_hash, so whether the beacon of step
    m is lost depends only on (receiver, sender, m): the nodes, hearing in any order, and the
    reference agree. Each chain starts good at m = 0."""

    KEEP = 64  # radio periods of chain state kept per link (an older stamp is recomputed)

    def __init__(self, model: GilbertElliott, receiver: int) -> None:
        self.model = model
        self.receiver = receiver
        self.links: dict[int, dict[int, bool]] = {}  # sender -> {m: bad}

    def bad_at(self, sender: int, m: int) -> bool:
        """The state of the link from sender at radio period m >= 0 (True = bad)."""
        states = self.links.setdefault(sender, {0: False})
        if m not in states:
            start = max((k for k in states if k < m), default=0)
            if start not in states:
                states.clear()
                states[0] = False
                start = 0
            bad = states[start]
            md = self.model
            for k in range(start, m):
                flip = unit_hash(2001, self.receiver, sender, k) < (
                    md.p_bad_to_good if bad else md.p_good_to_bad)
                bad = bad != flip
            states[m] = bad
            for old in [k for k in states if k < m - self.KEEP]:
                del states[old]
        return states[m]

    def lost(self, sender: int, m: int) -> bool:
        """True if the beacon of radio period m from sender is lost on this link."""
        md = self.model
        return unit_hash(2000, self.receiver, sender, m) < (
            md.loss_bad if self.bad_at(sender, m) else md.loss_good)


class RadioLoss:
    """Every loss model into one receiver: Bernoulli (radio_drop_fraction) and the
    Gilbert-Elliott links; a function of (receiver, sender, radio period) only."""

    def __init__(self, receiver: int, drop_fraction: float = 0.0,
                 bursts: LinkLoss | None = None) -> None:
        self.receiver = receiver
        self.drop_fraction = drop_fraction
        self.bursts = bursts

    @property
    def on(self) -> bool:
        return self.drop_fraction > 0.0 or self.bursts is not None

    def lost(self, sender: int, m: int) -> bool:
        """True if the beacon of radio period m from sender does not reach this receiver."""
        if self.drop_fraction > 0.0 and \
                unit_hash(1000, self.receiver, sender, m) < self.drop_fraction:
            return True
        return self.bursts is not None and self.bursts.lost(sender, m)


def radio_loss_of(params: AgentConfig, agent_id: int, radio_rate: float) -> RadioLoss:
    """The loss models of an agent's parameters (radio_drop_fraction, radio_burst_*)."""
    bursts = None
    if params.radio_burst_good_s > 0.0:
        bursts = LinkLoss(GilbertElliott.of_seconds(
            params.radio_burst_good_s, params.radio_burst_bad_s,
            params.radio_burst_loss_good, params.radio_burst_loss_bad, radio_rate),
            agent_id)
    return RadioLoss(agent_id, float(params.radio_drop_fraction), bursts)
