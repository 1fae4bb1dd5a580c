"""One aircraft's collision-avoidance agent: the five modules and the state between them.

The same class runs in the in-process engine and in the ROS 2 `agent` node; the transports only
feed it (own state, surveillance, datalink messages) and carry out what it returns (commands,
outgoing messages). Module by module:

- threat management (`set_threats`, scored by threats.ThreatManager for one or many agents);
- maneuver generation (`generate`);
- trajectory prediction (`prediction_requests` -> prediction.predict -> `set_predictions`), whose
  result goes out as a TrajectoryMessage (`outgoing`);
- maneuver evaluation (`evaluate`), with the tag cross-check;
- maneuver activation and recovery (`activate`).

Agreement (the paper's cross-check, which it leaves open): after each evaluation the agent compares
its solution with the tags its cooperative participants last sent. When some disagree, the one of
{itself and the disagreeing participants} with the smallest id keeps its own solution; every
other one takes the disagreeing participants' tags as fixed and picks its best reply to them. So
in one or two evaluation rounds (0.25 s each) every pair settles on the smallest id's choice,
never flip-flopping, and every aircraft decides the same way from the same data.
"""

from dataclasses import dataclass

import numpy as np

from . import dynamics as dyn
from .evaluation import common_grid, evaluate, MemberOptions, pad_matrix
from .flight import AutopilotCommand
from .generation import generate
from .prediction import maneuver_request, PRESENT_MOTION, present_motion, recovery_request


@dataclass
class TrajectoryMessage:
    """What one agent shares on the datalink at each prediction (10 Hz).

    :param positions: (3, K, 3) m ENU, the planned trajectories at stamp + (k+1) step
    :param tag: the sender's preferred maneuver ('' before its first evaluation)
    :param active: the maneuver it is flying ('' when none)
    :param current: (K, 3) m ENU, what it flies if nothing changes (its plan, or its maneuver)
    :param recovery: (K, 3) m ENU, its way back to its plan while active, else None
    """

    sender: str
    sequence: int
    stamp: float
    maneuvers: tuple
    positions: np.ndarray
    tag: str
    active: str
    wing_span: float
    position: np.ndarray  # m ENU at stamp
    velocity: np.ndarray  # m/s ENU at stamp
    current: np.ndarray = None
    recovery: np.ndarray = None


@dataclass
class Track:
    """What surveillance says of one other aircraft: time s, position m, velocity m/s (ENU)."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    cooperative: bool
    wing_span: float


class Tracks:
    """The latest surveillance picture, kept as the arrays it came in; Track objects on demand.

    A swarm of N gives every agent N tracks ten times a second; only a few are ever looked at.
    """

    def __init__(self, owner):
        self.owner = owner
        self.index = {}
        self._made = {}

    def update(self, time, ids, positions, velocities, cooperative, spans):
        """Replace the picture (arrays in the order of `ids`)."""
        self.time = time
        if getattr(self, '_ids', None) is not ids:
            self.index = {aircraft_id: k for k, aircraft_id in enumerate(ids)
                          if aircraft_id != self.owner}
            self._ids = ids
        self.positions, self.velocities = positions, velocities
        self.cooperative, self.spans = cooperative, spans
        self._made = {}  # the Tracks of this picture asked for so far

    def __contains__(self, aircraft_id):
        return aircraft_id in self.index

    def __getitem__(self, aircraft_id):
        track = self._made.get(aircraft_id)
        if track is None:
            k = self.index[aircraft_id]
            track = self._made[aircraft_id] = Track(
                self.time, np.asarray(self.positions[k], dtype=float),
                np.asarray(self.velocities[k], dtype=float), bool(self.cooperative[k]),
                float(self.spans[k]))
        return track


class Agent:
    """The collision-avoidance agent of one cooperative aircraft.

    :param aircraft_id: its id
    :param params: airframe parameter vector (its own performance, used to predict)
    :param algorithm: fwca_core.algorithm_config.AlgorithmConfig
    :param dsd: m, desired separation distance of MASD = DSD + the two spans
    :param cruise_speed: m/s, the speed its autothrottle holds
    :param wing_span: m
    :param message_max_age: s; a participant heard from longer ago counts as non-cooperative
    :param mailbox: where the transport keeps the latest accepted message of each sender (a
        mapping with get(sender)); None: the agent keeps its own, filled by `receive` (the ROS
        node). The in-process engine passes a view into its ReceiverBank's arrays instead of
        handing over tens of thousands of copies a second one by one.
    """

    def __init__(self, aircraft_id, params, algorithm, dsd, cruise_speed, wing_span,
                 message_max_age=1.0, mailbox=None):
        self.id = aircraft_id
        self.params = params
        self.algorithm = algorithm
        self.styles = {style.id: style for style in algorithm.maneuvers}
        self.dsd = dsd
        self.cruise_speed = cruise_speed
        self.wing_span = wing_span
        self.message_max_age = message_max_age
        self.step = algorithm.prediction_horizon_s / algorithm.prediction_points
        self.threats = []
        self.tracks = Tracks(aircraft_id)
        self.received = {} if mailbox is None else mailbox
        self.candidates = []
        self.trajectories = None  # (3, K, 3)
        self.trajectory_maneuvers = ()
        self.recovery_trajectory = None  # (1, K, 3) when active
        self.current_trajectory = None  # (1, K, 3): the command being flown, continued
        self.active_since = None
        self.threshold_extra = algorithm.lag_allowance_m
        self.last_margin = None  # (time s, worst PMR - threshold m) at the last activation check
        self.conflict = set()  # every participant since the activation
        self.participant_since = {}  # id -> time it became a participant
        self.heard = set()  # participants whose trajectories the last evaluation used
        self.prediction_time = None
        self.solution = {}
        self.preferred = ''
        self.agreement = True
        self.active = ''
        self.sequence = 0
        self.decisions = []
        self.events = []  # activations and recoveries: dicts with t, id, kind, maneuver

    # ---- inputs -------------------------------------------------------------------------
    def update_tracks(self, time, ids, positions, velocities, cooperative, spans):
        """Take a surveillance picture of the other aircraft (true states, maybe noisy)."""
        self.tracks.update(time, ids, positions, velocities, cooperative, spans)

    def receive(self, message):
        """Keep the latest accepted datalink message of each sender."""
        self.received[message.sender] = message

    def set_threats(self, threats, now=None):
        """Take the participants threats.ThreatManager chose (module 3, threat management)."""
        self.threats = list(threats)
        if now is not None:
            self.participant_since = {t.id: self.participant_since.get(t.id, now)
                                      for t in self.threats}

    def _awaiting(self, now):
        """Return whether a cooperative participant has not been heard yet, within max age.

        A new participant gets one message age to be heard (its trajectories used in an
        evaluation) before this aircraft acts alone on its present motion: at the start of a run
        nobody has heard anybody yet.
        """
        return any(self.tracks[t.id].cooperative and t.id not in self.heard
                   and now - self.participant_since.get(t.id, now) < self.message_max_age
                   for t in self.threats)

    # ---- module 1: generation -------------------------------------------------------------
    def generate(self, time, position, velocity, bank, altitude):
        """Choose three maneuver styles from the threats' geometry (module 1, generation)."""
        if not self.threats:
            self.candidates = []
            return self.candidates
        tracks = [self.tracks[t.id] for t in self.threats]
        last = self.active or self.preferred or None
        self.candidates = generate(
            self.algorithm.maneuvers, bank, position, velocity,
            [t.position for t in tracks], [t.velocity for t in tracks],
            [t.risk for t in self.threats], self.algorithm.prediction_horizon_s,
            last_preferred=last, altitude=altitude)
        return self.candidates

    # ---- module 2: prediction -------------------------------------------------------------
    def prediction_requests(self, state, command_now, plan_row):
        """Return what to predict now, from the dynamics state (module 2, first half).

        The three candidates (the active maneuver is predicted as it is being flown), then what
        the aircraft flies if nothing changes (when not active: its plan), or while active the
        recovery to the plan (`plan_row`), which decides when the conflict is over.
        """
        requests = []
        for style_id in self.candidates:
            style = None if style_id == self.active else self.styles[style_id]
            requests.append(maneuver_request(state, self.params, command_now, style,
                                             self.cruise_speed))
        if self.active:
            requests.append(recovery_request(state, self.params, plan_row))
        else:
            requests.append(maneuver_request(state, self.params, command_now, None,
                                             self.cruise_speed))
        return requests

    def set_predictions(self, time, positions):
        """Take the predicted trajectories (R, K, 3) (module 2, second half)."""
        count = len(self.candidates)
        self.prediction_time = time
        self.trajectories = positions[:count]
        self.trajectory_maneuvers = tuple(self.candidates)
        extra = positions[count:count + 1]
        if self.active:
            self.recovery_trajectory = extra
            self.current_trajectory = self.trajectories[
                self.trajectory_maneuvers.index(self.active)][None]
        else:
            self.recovery_trajectory = None
            self.current_trajectory = extra

    def outgoing(self, position, velocity):
        """Return the TrajectoryMessage to share now, or None when there is nothing to share."""
        if self.trajectories is None or not len(self.trajectory_maneuvers):
            return None
        self.sequence += 1
        return TrajectoryMessage(
            self.id, self.sequence, self.prediction_time, self.trajectory_maneuvers,
            self.trajectories, self.preferred, self.active, self.wing_span,
            np.asarray(position, dtype=float), np.asarray(velocity, dtype=float),
            self.current_trajectory[0],
            None if self.recovery_trajectory is None else self.recovery_trajectory[0])

    # ---- module 4: evaluation ------------------------------------------------------------
    def _fresh(self, other, now):
        message = self.received.get(other)
        if message is None or now - message.stamp > self.message_max_age:
            return None
        return message

    def _members(self, now):
        members = [MemberOptions(self.id, list(self.trajectory_maneuvers), self.trajectories,
                                 self.prediction_time, self.wing_span)]
        for threat in self.threats:
            message = self._fresh(threat.id, now) if self.tracks[threat.id].cooperative else None
            if message is not None:
                fixed = (message.maneuvers.index(message.active)
                         if message.active in message.maneuvers else None)
                members.append(MemberOptions(threat.id, list(message.maneuvers),
                                             message.positions, message.stamp,
                                             message.wing_span, fixed))
            else:
                track = self.tracks[threat.id]
                # Extrapolate from the track's time on the own prediction's grid.
                lead = self.prediction_time - track.time
                positions = present_motion(track.position + lead * track.velocity,
                                           track.velocity, self.algorithm.prediction_horizon_s,
                                           self.algorithm.prediction_points)
                members.append(MemberOptions(threat.id, [PRESENT_MOTION], positions,
                                             self.prediction_time, track.wing_span, 0))
        return members

    def evaluate(self, now, trigger='schedule'):
        """Score every combination, choose, tag, cross-check (module 4); return the decision.

        :param trigger: 'schedule' (the 4 Hz clock) or 'activation' (the check before a maneuver,
            which takes every participant's tag as fixed and picks the best reply to them)
        """
        if not self.threats or self.trajectories is None:
            self.solution, self.preferred, self.agreement = {}, '', True
            return None
        members = self._members(now)
        self.heard = {m.id for m in members[1:] if m.maneuvers != [PRESENT_MOTION]}
        if trigger == 'activation':
            # About to fly: reply best to what each participant has declared it will fly.
            for member in members[1:]:
                message = self._fresh(member.id, now)
                if message is not None and message.tag in member.maneuvers:
                    member.fixed = member.maneuvers.index(message.tag)
        result = evaluate(members, self.algorithm.ud_a, self.algorithm.ud_b, self.step,
                          self.algorithm.prediction_points)
        solution = self._named(result, members, result.best)
        disagreeing = []
        for member in members[1:]:
            message = self._fresh(member.id, now)
            if message is not None and message.tag and message.tag != solution[member.id]:
                disagreeing.append(member)
        resolution = 'agreed' if not disagreeing else 'leader'
        if disagreeing and min([self.id] + [m.id for m in disagreeing]) != self.id:
            for member in disagreeing:
                tag = self._fresh(member.id, now).tag
                if tag in member.maneuvers:
                    member.fixed = member.maneuvers.index(tag)
            result = evaluate(members, self.algorithm.ud_a, self.algorithm.ud_b, self.step,
                              self.algorithm.prediction_points)
            solution = self._named(result, members, result.best)
            resolution = 'follow'
        self.solution = solution
        self.preferred = solution[self.id]
        self.agreement = not disagreeing
        decision = {
            't': round(now, 3), 'id': self.id, 'module': 'evaluation', 'trigger': trigger,
            'participants': [t.id for t in self.threats],
            'options': {m.id: list(m.maneuvers) for m in members},
            # members whose option is fixed: flying it already, or (for a follower) its tag
            'committed': {m.id: m.maneuvers[m.fixed] for m in members if m.fixed is not None
                          and m.maneuvers != [PRESENT_MOTION]},
            'scores': _scores(result, members),
            'solution': solution, 'tag': self.preferred, 'agreement': self.agreement,
            'resolution': resolution}
        self.decisions.append(decision)
        return decision

    @staticmethod
    def _named(result, members, choice):
        by_id = {m.id: m for m in members}
        return {member_id: by_id[member_id].maneuvers[int(option)]
                for member_id, option in choice.items()}

    # ---- module 5: activation ------------------------------------------------------------
    def masd(self, other_span):
        """Return MASD = DSD + the two wing spans, m (eq. 9)."""
        return self.dsd + self.wing_span + other_span

    def threshold(self, other_span):
        """Return what PMR is compared with: MASD plus the configured lag allowance, m."""
        return self.masd(other_span) + self.threshold_extra

    def _futures(self, other, maneuver, now, kind):
        """Return [(positions (1, K, 3), t0)] another aircraft may fly.

        kind 'chosen': the maneuver it flies or has tagged as preferred (else the one this
        aircraft's evaluation chose for it);
        kind 'recovery check': what it flies if nothing changes, and, while it is active, its
        recovery too (it may recover at the same moment as this aircraft).
        """
        message = self._fresh(other, now) if self.tracks[other].cooperative else None
        if message is None:
            track = self.tracks[other]
            lead = self.prediction_time - track.time
            return [(present_motion(track.position + lead * track.velocity, track.velocity,
                                    self.algorithm.prediction_horizon_s,
                                    self.algorithm.prediction_points), self.prediction_time)]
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

    def _range(self, own_positions, positions, t0):
        """Return the cone-to-cone predicted minimum range, m (eq. 10, radii subtracted)."""
        times = common_grid([self.prediction_time, t0], self.step,
                            self.algorithm.prediction_points)
        return float(pad_matrix(own_positions, self.prediction_time, positions, t0, times,
                                self.algorithm.ud_a, self.algorithm.ud_b, self.step).min())

    def predicted_minimum_ranges(self, own_positions, now, kind='chosen', others=None):
        """Return {aircraft: (PMR m, threshold m)} of an own trajectory (1, K, 3).

        :param others: ids to check (default: the participants)
        """
        ranges = {}
        others = [t.id for t in self.threats] if others is None else sorted(others)
        for other in others:
            futures = self._futures(other, self.solution.get(other, ''), now, kind)
            pmr = min(self._range(own_positions, positions, t0) for positions, t0 in futures)
            ranges[other] = (pmr, self.threshold(self.tracks[other].wing_span))
        return ranges

    def _crossing(self, now):
        """Return (ranges, whether the preferred's PMR is below the threshold or soon will be).

        The check runs every activation period: it fires now if, at the rate the margin is
        shrinking, the margin would be gone by the next check (else the late check costs up to
        closing speed x period of separation).
        """
        ranges = self.predicted_minimum_ranges(self._own(self.preferred), now)
        margin = min(pmr - limit for pmr, limit in ranges.values())
        previous, self.last_margin = self.last_margin, (now, margin)
        period = 1.0 / self.algorithm.activation_rate_hz
        trend = 0.0
        if previous is not None and 0.0 < now - previous[0] <= 1.5 * period:
            trend = (margin - previous[1]) / (now - previous[0]) * period
        return ranges, margin < 0.0 or margin + min(trend, 0.0) < 0.0

    def _own(self, maneuver):
        k = self.trajectory_maneuvers.index(maneuver)
        return self.trajectories[k:k + 1]

    def activate(self, now, plan):
        """Return the AutopilotCommand to fly now, or None to keep flying (module 5).

        Activates the preferred maneuver when its PMR to some participant falls below the
        threshold (MASD + lag allowance), or would by the next check at the rate it is
        falling. While active: recovers to `plan` (an AutopilotCommand
        'hold') once the recovery trajectory keeps the threshold to every aircraft that has been a
        participant since the activation, over the
        whole horizon, against what each participant flies if nothing changes and against its own
        recovery (the conflict is gone, and recovering cannot lead back into it); otherwise,
        after `min_dwell`, switches to a new preferred maneuver when the active one no longer
        keeps the threshold and the new one improves the PMR by `switch_gain`.
        """
        if self.trajectories is None:
            return None
        if not self.active:
            if not self.threats or not self.preferred or \
                    self.preferred not in self.trajectory_maneuvers:
                self.last_margin = None
                return None
            if self._awaiting(now):
                return None
            ranges, crossing = self._crossing(now)
            if not crossing:
                return None
            # The paper's cross-check before a maneuver is flown: evaluate afresh on what has
            # arrived since the last (4 Hz) evaluation, and fly that preferred maneuver.
            self.evaluate(now, trigger='activation')
            if not self.preferred or self.preferred not in self.trajectory_maneuvers:
                return None
            ranges = self.predicted_minimum_ranges(self._own(self.preferred), now)
            return self._start(now, self.preferred, ranges, 'activation')
        self.conflict.update(t.id for t in self.threats)
        if self.recovery_trajectory is not None:
            ranges = self.predicted_minimum_ranges(self.recovery_trajectory, now,
                                                   'recovery check', self.conflict)
            if all(pmr >= limit for pmr, limit in ranges.values()):
                return self._recover(now, plan, ranges)
        dwelt = now - self.active_since >= self.algorithm.min_dwell_s - 1e-9
        if dwelt and self.threats and self.preferred and self.preferred != self.active and \
                self.preferred in self.trajectory_maneuvers:
            current = self.predicted_minimum_ranges(self._own(self.active), now)
            if any(pmr < limit for pmr, limit in current.values()):
                proposed = self.predicted_minimum_ranges(self._own(self.preferred), now)
                worst_now = min(p for p, _ in current.values())
                if min(p for p, _ in proposed.values()) >= worst_now + \
                        self.algorithm.switch_gain_m:
                    return self._start(now, self.preferred, proposed, 'switch')
        return None

    def _start(self, now, maneuver, ranges, kind):
        self.active = maneuver
        self.active_since = now
        style = self.styles[maneuver]
        self.events.append({'t': round(now, 3), 'id': self.id, 'kind': kind,
                            'maneuver': maneuver, 'ranges': _rounded(ranges)})
        return AutopilotCommand(mode='maneuver', bank_increment=style.bank_increment_rad,
                                load_factor=style.load_factor, maneuver=maneuver)

    def _recover(self, now, plan, ranges):
        self.events.append({'t': round(now, 3), 'id': self.id, 'kind': 'recovery',
                            'maneuver': self.active, 'ranges': _rounded(ranges)})
        self.active = ''
        self.active_since = None
        self.preferred = ''
        self.conflict = set()
        self.last_margin = None
        return plan


def _scores(result, members):
    """Return every combination's score, best first, as columns (compact and cheap to build).

    members: the ids, canonical order; combinations: one row of maneuver ids per combination;
    touching: some pair's PAD <= 0; overlap_m: total overlap of touching cones, m; cost: sum of
    1/PAD over the positive pairs, 1/m.
    """
    by_id = {m.id: m for m in members}
    rows = result.combinations[result.order]
    # Column by column through object arrays: a Python loop per row costs several times more.
    columns = [np.array(by_id[member_id].maneuvers, dtype=object)[rows[:, k]].tolist()
               for k, member_id in enumerate(result.members)]
    return {'members': list(result.members),
            'combinations': [list(row) for row in zip(*columns)],
            'touching': result.overlap[result.order].tolist(),
            'overlap_m': np.round(result.depth[result.order], 3).tolist(),
            'cost': np.round(result.cost[result.order], 6).tolist()}


def _rounded(ranges):
    return {k: [round(float(pmr), 3), round(float(limit), 3)] for k, (pmr, limit) in
            ranges.items()}


def own_kinematics(state):
    """Return (position m, velocity m/s, bank rad, altitude m) ENU of a dynamics state row."""
    values = state.tolist()  # plain floats: numpy scalars cost more than the arithmetic
    rotation = dyn.rotation_ned_from_frd(*values[dyn.X_Q0:dyn.X_Q3 + 1])
    north, east, down = dyn.ned_from_frd(rotation, *values[dyn.X_U:dyn.X_W + 1])
    position = np.array([values[dyn.X_EAST], values[dyn.X_NORTH], -values[dyn.X_DOWN]])
    return position, np.array([east, north, -down]), dyn.bank_of(rotation), float(position[2])
