"""Burst loss on the radio: a Gilbert-Elliott channel per directed link (issue 14). Pure.

Real radios lose beacons in bursts (fading, occlusion), not one by one: Gilbert (1960) and
Elliott (1963) model a link as a two-state Markov chain, good and bad, each with its own loss
probability. Here the chain of link sender -> receiver steps once per beacon the receiver
hears from that sender (one radio period), seeded by the pair, so a lossy run is reproducible.
`radio_drop_fraction` stays the Bernoulli case (one state).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


class LinkLoss:
    """The Gilbert-Elliott chains of every link into one receiver; each starts good."""

    def __init__(self, model: GilbertElliott, receiver: int) -> None:
        self.model = model
        self.receiver = receiver
        self.links: dict[int, tuple[np.random.Generator, bool]] = {}  # sender -> (rng, bad)

    def lost(self, sender: int) -> bool:
        """Step the link from sender one radio period; True if this beacon is lost."""
        rng, bad = self.links.get(sender) or (
            np.random.default_rng([2000, self.receiver, sender]), False)
        m = self.model
        lost = rng.random() < (m.loss_bad if bad else m.loss_good)
        flip = rng.random() < (m.p_bad_to_good if bad else m.p_good_to_bad)
        self.links[sender] = (rng, bad != flip)
        return lost
