"""Maneuver activation (paper section 7), recovery and switching: when to fly, and when to stop.

PMR, the predicted minimum range of an own trajectory to another aircraft, is the cone-to-cone
PAD of eq. 10 (radii subtracted) against what that aircraft may fly. The preferred maneuver is
flown when its PMR to some participant falls below the threshold, MASD (eq. 9: DSD + the two
wing spans) plus the configured lag allowance, or would by the next check at the rate it is
falling: the last safe moment. While active: recover to the plan once the recovery trajectory
keeps the threshold to every aircraft that has been a participant since the activation; else,
after `min_dwell`, switch to a new preferred maneuver when the active one no longer keeps the
threshold and the new one improves the PMR by `switch_gain`.
"""

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
import math
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .algorithm_config import AlgorithmConfig, ManeuverStyle, masd
from .evaluation import Choice, worst_pads
from .flight import AutopilotCommand

if TYPE_CHECKING:
    from .belief import Belief


@dataclass
class Commitment:
    """The maneuver being flown, if any.

    active: its id ('' when none); since: s, when it started; conflict: every participant since
    then; last_margin: the last activation check's (time s, worst PMR - threshold m).
    """

    active: str = ''
    since: float | None = None
    conflict: set = field(default_factory=set)
    last_margin: tuple | None = None


class Activation:
    """Module 5 of one aircraft: decides, from its Belief and Choice, what to fly.

    :param dsd: m, desired separation distance of MASD
    :param wing_span: m, its own
    """

    def __init__(self, algorithm: AlgorithmConfig, dsd: float, wing_span: float,
                 styles: Mapping[str, ManeuverStyle]) -> None:
        self.algorithm = algorithm
        self.dsd = dsd
        self.wing_span = wing_span
        self.styles = styles
        self.threshold_extra = algorithm.lag_allowance_m
        self.step = algorithm.prediction_horizon_s / algorithm.prediction_points
        self.commitment = Commitment()
        # activations, switches and recoveries: dicts with t, id, kind, maneuver
        self.events: list[dict[str, Any]] = []

    def threshold(self, other_span: float) -> float:
        """Return what PMR is compared with: MASD plus the configured lag allowance, m."""
        return masd(self.dsd, self.wing_span, other_span) + self.threshold_extra

    # ---- PMR -----------------------------------------------------------------------------
    def _futures(self, belief, other, maneuver, now, kind):
        """Return [(positions (1, K, 3), t0)] another aircraft may fly.

        kind 'chosen': the maneuver it flies or has tagged as preferred (else the one this
        aircraft's evaluation chose for it);
        kind 'recovery check': what it flies if nothing changes, and, while it is active, its
        recovery too (it may recover at the same moment as this aircraft).
        """
        message = belief.heard_from(other, now)
        if message is None:
            return [(belief.extrapolated(other, self.algorithm.prediction_horizon_s,
                                         self.algorithm.prediction_points), belief.own.time)]
        if kind == 'recovery check':
            futures = [(message.current[None], message.stamp)]
            if message.recovery is not None:
                futures.append((message.recovery[None], message.stamp))
            return futures
        # What it says it flies beats what this aircraft's evaluation assumed for it: their
        # participant sets may differ, and its tag is its own best choice.
        name = message.active or message.tag
        if name not in message.maneuvers:
            name = maneuver
        if name in message.maneuvers:
            k = message.maneuvers.index(name)
            return [(message.positions[k:k + 1], message.stamp)]
        return [(message.current[None], message.stamp)]

    def predicted_minimum_ranges(self, belief: 'Belief', choice: Choice, own_positions: ArrayLike,
                                 now: float, kind: str = 'chosen',
                                 others: Iterable[str] | None = None
                                 ) -> dict[str, tuple[float, float]]:
        """Return {aircraft: (PMR m, threshold m)} of an own trajectory (1, K, 3).

        :param others: ids to check (default: the participants)
        """
        others = [t.id for t in belief.threats] if others is None else sorted(others)
        futures = [(other, positions, t0) for other in others for positions, t0 in
                   self._futures(belief, other, choice.solution.get(other, ''), now, kind)]
        if not futures:
            return {}
        # The cone-to-cone predicted minimum range of each future (eq. 10, radii subtracted),
        # all in one compiled call.
        assert belief.own.time is not None  # own_positions were predicted
        ranges_m = worst_pads(own_positions, belief.own.time,
                              np.stack([positions for _, positions, _ in futures]),
                              [1] * len(futures), [t0 for _, _, t0 in futures],
                              self.algorithm.ud_a, self.algorithm.ud_b, self.step,
                              self.algorithm.prediction_points).tolist()
        pmr: dict[str, float] = {}
        for (other, _, _), value in zip(futures, ranges_m):
            pmr[other] = min(pmr.get(other, math.inf), value)
        return {other: (pmr[other], self.threshold(belief.tracks[other].wing_span))
                for other in others}

    def _crossing(self, belief, choice, now):
        """Return (ranges, whether the preferred's PMR is below the threshold or soon will be).

        The check runs every activation period: it fires now if, at the rate the margin is
        shrinking, the margin would be gone by the next check (else the late check costs up to
        closing speed x period of separation).
        """
        commitment = self.commitment
        ranges = self.predicted_minimum_ranges(belief, choice, belief.own.of(choice.preferred),
                                               now)
        margin = min(pmr - limit for pmr, limit in ranges.values())
        previous, commitment.last_margin = commitment.last_margin, (now, margin)
        period = 1.0 / self.algorithm.activation_rate_hz
        trend = 0.0
        if previous is not None and 0.0 < now - previous[0] <= 1.5 * period:
            trend = (margin - previous[1]) / (now - previous[0]) * period
        return ranges, margin < 0.0 or margin + min(trend, 0.0) < 0.0

    # ---- the decision ----------------------------------------------------------------------
    def awaiting(self, belief: 'Belief', choice: Choice, now: float) -> bool:
        """Return whether a cooperative participant has not been heard yet, within max age.

        A new participant gets one message age to be heard (its trajectories used in an
        evaluation) before this aircraft acts alone on its present motion: at the start of a run
        nobody has heard anybody yet.
        """
        return any(belief.tracks[t.id].cooperative and t.id not in choice.heard
                   and now - belief.participant_since.get(t.id, now) < belief.message_max_age
                   for t in belief.threats)

    def should_activate(self, belief: 'Belief', choice: Choice, now: float) -> bool:
        """Return whether the preferred maneuver must be flown now (not active yet)."""
        if not belief.threats or not choice.preferred or \
                choice.preferred not in belief.own.maneuvers:
            self.commitment.last_margin = None
            return False
        if self.awaiting(belief, choice, now):
            return False
        return self._crossing(belief, choice, now)[1]

    def activate(self, belief: 'Belief', choice: Choice, now: float,
                 owner: str) -> AutopilotCommand | None:
        """Fly the preferred maneuver of a (re-checked) Choice; return its AutopilotCommand."""
        if not choice.preferred or choice.preferred not in belief.own.maneuvers:
            return None
        ranges = self.predicted_minimum_ranges(belief, choice, belief.own.of(choice.preferred),
                                               now)
        return self._start(now, owner, choice.preferred, ranges, 'activation')

    def while_active(self, belief: 'Belief', choice: Choice, now: float, plan: AutopilotCommand,
                     owner: str) -> AutopilotCommand | None:
        """Return the command to fly while a maneuver is active (recovery, switch), or None."""
        commitment = self.commitment
        commitment.conflict.update(t.id for t in belief.threats)
        if belief.own.recovery is not None:
            ranges = self.predicted_minimum_ranges(belief, choice, belief.own.recovery, now,
                                                   'recovery check', commitment.conflict)
            if all(pmr >= limit for pmr, limit in ranges.values()):
                return self._recover(now, owner, plan, ranges)
        dwelt = now - commitment.since >= self.algorithm.min_dwell_s - 1e-9  # type: ignore[operator]  # since is set while active
        if dwelt and belief.threats and choice.preferred and \
                choice.preferred != commitment.active and \
                choice.preferred in belief.own.maneuvers:
            current = self.predicted_minimum_ranges(belief, choice,
                                                    belief.own.of(commitment.active), now)
            if any(pmr < limit for pmr, limit in current.values()):
                proposed = self.predicted_minimum_ranges(belief, choice,
                                                         belief.own.of(choice.preferred), now)
                worst_now = min(p for p, _ in current.values())
                if min(p for p, _ in proposed.values()) >= worst_now + \
                        self.algorithm.switch_gain_m:
                    return self._start(now, owner, choice.preferred, proposed, 'switch')
        return None

    def _start(self, now, owner, maneuver, ranges, kind):
        self.commitment.active = maneuver
        self.commitment.since = now
        style = self.styles[maneuver]
        self.events.append({'t': round(now, 3), 'id': owner, 'kind': kind,
                            'maneuver': maneuver, 'ranges': _rounded(ranges)})
        return AutopilotCommand(mode='maneuver', bank_increment=style.bank_increment_rad,
                                load_factor=style.load_factor, maneuver=maneuver)

    def _recover(self, now, owner, plan, ranges):
        self.events.append({'t': round(now, 3), 'id': owner, 'kind': 'recovery',
                            'maneuver': self.commitment.active, 'ranges': _rounded(ranges)})
        self.commitment = Commitment()
        return plan


def _rounded(ranges):
    return {k: [round(float(pmr), 3), round(float(limit), 3)] for k, (pmr, limit) in
            ranges.items()}
