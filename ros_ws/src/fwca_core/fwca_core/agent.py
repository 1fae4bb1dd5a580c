"""One aircraft's collision-avoidance agent (the `paper` strategy): the five modules, composed.

The same class runs in the in-process engine and in the ROS 2 `agent` node; the transports only
feed it (own state, surveillance, datalink messages) and carry out what it returns (commands,
outgoing messages). What the aircraft knows is one belief.Belief; the modules, one file each:

- threat management (threats.py): `set_threats`, scored by threats.ThreatManager;
- maneuver generation (generation.py): `generate`;
- trajectory prediction (prediction.py): `prediction_requests`, `set_predictions`, whose result
  goes out as a belief.TrajectoryMessage (`outgoing`);
- maneuver evaluation (evaluation.py), with the tag cross-check of agreement.py: `evaluate`;
- maneuver activation, recovery and switching (activation.py): `activate`.
"""


from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import dynamics as dyn
from .activation import Activation
from .algorithm_config import masd
from .belief import Belief, TrajectoryMessage
from .evaluation import Choice, choose
from .generation import generate
from .prediction import in_measured_air, keep_predictions, requests_for

if TYPE_CHECKING:
    from .algorithm_config import AlgorithmConfig
    from .flight import AutopilotCommand
    from .prediction import PredictionRequest
    from .threats import Threat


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

    def __init__(self, aircraft_id: str, params: NDArray[np.float64],
                 algorithm: 'AlgorithmConfig', dsd: float, cruise_speed: float,
                 wing_span: float, message_max_age: float = 1.0, mailbox: Any = None) -> None:
        self.id = aircraft_id
        self.params = params
        self.algorithm = algorithm
        self.styles = {style.id: style for style in algorithm.maneuvers}
        self.dsd = dsd
        self.cruise_speed = cruise_speed
        self.wing_span = wing_span
        self.step = algorithm.prediction_horizon_s / algorithm.prediction_points
        self.belief = Belief(aircraft_id, message_max_age, mailbox)
        self.choice = Choice()
        self.activation = Activation(algorithm, dsd, wing_span, self.styles)
        self.candidates: list[str] = []
        self.sequence = 0
        self.decisions: list[dict] = []
        self.log_decisions = True  # False: keep no decision log (it is no input to any decision)

    # ---- what the transports and viewers read ------------------------------------------
    @property
    def events(self) -> list[dict]:
        """Activations, switches and recoveries: dicts with t, id, kind, maneuver, ranges."""
        return self.activation.events

    @property
    def counters(self) -> dict[str, int]:
        """No coordination counts: the paper's cross-check agrees by construction."""
        return {}

    @property
    def trajectories(self) -> NDArray[np.float64] | None:
        """(M, K, 3) m ENU: the candidates' trajectories of the last prediction, or None."""
        return self.belief.own.positions

    @property
    def trajectory_maneuvers(self) -> tuple:
        """The candidates of the last prediction, in the order of `trajectories`."""
        return self.belief.own.maneuvers

    @property
    def preferred(self) -> str:
        """The maneuver the last evaluation chose for this aircraft (its tag), or ''."""
        return self.choice.preferred

    @property
    def active(self) -> str:
        """The maneuver being flown, or ''."""
        return self.activation.commitment.active

    def masd(self, other_span: float) -> float:
        """Return MASD = DSD + the two wing spans, m (eq. 9)."""
        return masd(self.dsd, self.wing_span, other_span)

    # ---- inputs ----------------------------------------------------------------------------
    def update_tracks(self, time: float, ids: list, positions: NDArray[np.float64],
                      velocities: NDArray[np.float64], cooperative: NDArray[np.bool_],
                      spans: NDArray[np.float64]) -> None:
        """Take a surveillance picture of the other aircraft (true states, maybe noisy)."""
        self.belief.tracks.update(time, ids, positions, velocities, cooperative, spans)

    def receive(self, message: TrajectoryMessage) -> None:
        """Keep the latest accepted datalink message of each sender."""
        self.belief.messages[message.sender] = message

    def set_threats(self, threats: 'list[Threat]', now: float | None = None) -> None:
        """Take the participants threats.ThreatManager chose (threat management)."""
        self.belief.set_threats(threats, now)

    # ---- modules 1 and 2: generation, prediction -------------------------------------------
    def generate(self, time: float, position: ArrayLike, velocity: ArrayLike, bank: float,
                 altitude: float) -> list[str]:
        """Choose three maneuver styles from the threats' geometry (generation)."""
        threats = self.belief.threats
        if not threats:
            self.candidates = []
            return self.candidates
        tracks = [self.belief.tracks[t.id] for t in threats]
        self.candidates = generate(
            self.algorithm.maneuvers, bank, position, velocity,
            [t.position for t in tracks], [t.velocity for t in tracks],
            [t.risk for t in threats], self.algorithm.prediction_horizon_s,
            last_preferred=self.active or self.preferred or None, altitude=altitude)
        return self.candidates

    def prediction_requests(self, state: NDArray[np.float64], command_now: NDArray[np.float64],
                            plan_row: NDArray[np.float64],
                            gust: NDArray[np.float64] | None = None) -> 'list[PredictionRequest]':
        """Return what to predict now from the dynamics state (prediction.requests_for).

        :param gust: m/s body FRD, the gust the air data read (OwnState.gust); None: calm
        """
        params = self.params if gust is None else in_measured_air(self.params, gust)
        return requests_for(self.candidates, self.active, self.styles, state, params,
                            command_now, plan_row, self.cruise_speed)

    def set_predictions(self, time: float, positions: NDArray[np.float64]) -> None:
        """Take the predicted trajectories (R, K, 3) of `prediction_requests`."""
        keep_predictions(self.belief.own, time, self.candidates, self.active, positions)

    def outgoing(self, position: ArrayLike,
                 velocity: ArrayLike) -> TrajectoryMessage | None:
        """Return the TrajectoryMessage to share now, or None when there is nothing to share."""
        own = self.belief.own
        if own.positions is None or not len(own.maneuvers):
            return None
        assert own.time is not None and own.current is not None  # set with the positions
        self.sequence += 1
        return TrajectoryMessage(
            self.id, self.sequence, own.time, own.maneuvers, own.positions, self.preferred,
            self.active, self.wing_span, np.asarray(position, dtype=float),
            np.asarray(velocity, dtype=float), own.current[0],
            None if own.recovery is None else own.recovery[0])

    # ---- modules 4 and 5: evaluation, activation --------------------------------------------
    def evaluate(self, now: float, trigger: str = 'schedule') -> dict | None:
        """Score every combination, choose, tag, cross-check; return the decision (or None)."""
        choice, decision = choose(self.belief, self.id, self.wing_span, self.algorithm, now,
                                  trigger, self.log_decisions)
        if decision is None:
            choice.heard = self.choice.heard
        elif self.log_decisions:
            self.decisions.append(decision)
        self.choice = choice
        return decision

    def predicted_minimum_ranges(self, own_positions: NDArray[np.float64], now: float,
                                 kind: str = 'chosen',
                                 others: Any = None) -> dict[str, tuple[float, float]]:
        """Return {aircraft: (PMR m, threshold m)} of an own trajectory (1, K, 3)."""
        return self.activation.predicted_minimum_ranges(self.belief, self.choice,
                                                        own_positions, now, kind, others)

    def activate(self, now: float, plan: 'AutopilotCommand') -> 'AutopilotCommand | None':
        """Return the AutopilotCommand to fly now, or None to keep flying (activation.py).

        :param plan: the AutopilotCommand 'hold' of the aircraft's plan, to recover to
        """
        if self.belief.own.positions is None:
            return None
        if not self.active:
            if not self.activation.should_activate(self.belief, self.choice, now):
                return None
            # The paper's cross-check before a maneuver is flown: evaluate afresh on what has
            # arrived since the last (4 Hz) evaluation, and fly that preferred maneuver.
            self.evaluate(now, trigger='activation')
            return self.activation.activate(self.belief, self.choice, now, self.id)
        command = self.activation.while_active(self.belief, self.choice, now, plan, self.id)
        if not self.active:  # recovered: nothing is preferred until the next evaluation
            self.choice.preferred = ''
        return command


def own_kinematics(
        state: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float,
                                             float]:
    """Return (position m, velocity m/s, bank rad, altitude m) ENU of a dynamics state row."""
    values = state.tolist()  # plain floats: numpy scalars cost more than the arithmetic
    rotation = dyn.rotation_ned_from_frd(*values[dyn.X_Q0:dyn.X_Q3 + 1])
    north, east, down = dyn.ned_from_frd(rotation, *values[dyn.X_U:dyn.X_W + 1])
    position = np.array(dyn.swap_enu_ned(*values[dyn.X_NORTH:dyn.X_DOWN + 1]))
    return (position, np.array(dyn.swap_enu_ned(north, east, down)), dyn.bank_of(rotation),
            float(position[2]))
