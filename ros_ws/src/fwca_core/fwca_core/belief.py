"""What one aircraft believes: the state the five modules share, in one structure.

- `tracks`: the latest surveillance picture of the other aircraft;
- `messages`: the latest accepted datalink message of each sender (TrajectoryMessage);
- `threats`: the participants threat management chose, and since when each has been one;
- `own`: its own planned trajectories (OwnTrajectories), from its last prediction.

Modules read and write a Belief; nothing else passes between them (what the aircraft has decided
lives in agent.Decision).
"""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .prediction import present_motion

if TYPE_CHECKING:
    from .threats import Threat

Floats = NDArray[np.float64]  # an array of floats


@dataclass
class TrajectoryMessage:
    """What one agent shares on the datalink at each prediction (10 Hz).

    :param positions: (3, K, 3) m ENU, the planned trajectories at stamp + (k+1) step
    :param tag: the sender's preferred maneuver ('' before its first evaluation)
    :param active: the maneuver it is flying ('' when none)
    :param current: (K, 3) m ENU, what it flies if nothing changes (its plan, or its maneuver)
    :param recovery: (K, 3) m ENU, its way back to its plan while active, else None
    :param intent_format: '<strategy>/<version>' of `intent`, '' when the strategy sends none
    :param intent: bytes the sender's strategy owns (its intents, versions); b'' when none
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
    current: np.ndarray | None = None
    recovery: np.ndarray | None = None
    intent_format: str = ''
    intent: bytes = b''

    @cached_property
    def options(self) -> np.ndarray:
        """(1 + M, K, 3) m ENU: `current`, then `positions` (a message is never changed)."""
        assert self.current is not None
        return np.concatenate([self.current[None], self.positions])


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

    def __init__(self, owner: str):
        self.owner = owner
        self.index: dict[str, int] = {}
        self._made: dict[str, Track] = {}
        self._ids: Sequence[str] | None = None

    def update(self, time: float, ids: Sequence[str], positions: Floats, velocities: Floats,
               cooperative: NDArray[np.bool_], spans: Floats) -> None:
        """Replace the picture (arrays in the order of `ids`)."""
        self.time = time
        if self._ids is not ids:
            self.index = {aircraft_id: k for k, aircraft_id in enumerate(ids)
                          if aircraft_id != self.owner}
            self._ids = ids
        self.positions, self.velocities = positions, velocities
        self.cooperative, self.spans = cooperative, spans
        self._made = {}  # the Tracks of this picture asked for so far

    def __contains__(self, aircraft_id):
        return aircraft_id in self.index

    def cooperative_of(self, aircraft_id) -> bool:
        """Return whether one aircraft of the picture is cooperative (no Track made)."""
        return bool(self.cooperative[self.index[aircraft_id]])

    def __getitem__(self, aircraft_id) -> Track:
        track = self._made.get(aircraft_id)
        if track is None:
            k = self.index[aircraft_id]
            track = self._made[aircraft_id] = Track(
                self.time, np.asarray(self.positions[k], dtype=float),
                np.asarray(self.velocities[k], dtype=float), bool(self.cooperative[k]),
                float(self.spans[k]))
        return track


@dataclass
class OwnTrajectories:
    """The aircraft's own predictions of its last prediction cycle.

    maneuvers: the candidates, in the order of `positions` (M, K, 3) m ENU; time: s, when they
    were predicted; current (1, K, 3): what it flies if nothing changes; recovery (1, K, 3): its
    way back to the plan while a maneuver is active, else None.
    """

    time: float | None = None
    maneuvers: tuple = ()
    positions: np.ndarray | None = None
    current: np.ndarray | None = None
    recovery: np.ndarray | None = None

    def of(self, maneuver: str) -> np.ndarray:
        """Return the (1, K, 3) trajectory of one candidate."""
        k = self.maneuvers.index(maneuver)
        return self.positions[k:k + 1]  # type: ignore[index]  # None before a prediction


@dataclass
class Belief:
    """Everything one aircraft knows (see the module docstring).

    :param owner: its id
    :param message_max_age: s; a message older than this is not believed
    :param messages: a mapping with get(sender) (the in-process engine passes a view into its
        ReceiverBank's arrays; the ROS node lets the agent keep a dict)
    """

    owner: str
    message_max_age: float
    messages: Any = None  # a mapping with get(sender); __post_init__ makes None a dict
    tracks: Tracks = None  # type: ignore[assignment]  # __post_init__ makes None a Tracks
    threats: list = field(default_factory=list)
    participant_since: dict = field(default_factory=dict)  # id -> time it became a participant
    own: OwnTrajectories = field(default_factory=OwnTrajectories)

    def __post_init__(self):
        if self.messages is None:
            self.messages = {}
        if self.tracks is None:
            self.tracks = Tracks(self.owner)

    def set_threats(self, threats: Iterable['Threat'], now: float | None = None) -> None:
        """Take the participants threat management chose, noting since when each is one."""
        self.threats = list(threats)
        if now is not None:
            self.participant_since = {t.id: self.participant_since.get(t.id, now)
                                      for t in self.threats}

    def fresh(self, other: str, now: float) -> TrajectoryMessage | None:
        """Return the latest message of `other` if it is recent enough to believe, else None."""
        message = self.messages.get(other)
        if message is None or now - message.stamp > self.message_max_age:
            return None
        return message

    def heard_from(self, other: str, now: float) -> TrajectoryMessage | None:
        """Return `other`'s fresh message if it cooperates, else None (its track is all)."""
        return self.fresh(other, now) if self.tracks[other].cooperative else None

    def extrapolated(self, other: str, horizon: float, points: int) -> np.ndarray:
        """Return (1, K, 3): `other`'s track flown straight on, on the own prediction's grid."""
        track = self.tracks[other]
        lead = self.own.time - track.time  # type: ignore[operator]  # None before a prediction
        return present_motion(track.position + lead * track.velocity, track.velocity,
                              horizon, points)
