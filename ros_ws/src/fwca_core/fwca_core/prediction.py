"""Trajectory prediction (paper section 4): the planned trajectories of candidate maneuvers.

Each trajectory is the aircraft's own 6DOF model and autopilot (`dynamics.closed_loop_derivative`,
with that aircraft's airframe parameters) flown from its present state with the maneuver's command,
sampled at `points` instants dt = horizon / points ... horizon, each with the cone radius
UD(dt) = a dt^2 + b dt (eq. 11). Every requested trajectory of every aircraft goes through one
compiled call (`dynamics.fly_positions`), in RK4 steps of the sample interval or, for an
airframe too fast for that, of a whole fraction of it (`prediction_substeps`): the positions stay
within PREDICTION_TOLERANCE_M of a fine integration over the horizon (docs/algorithm.md).
An aircraft predicts in the steady wind it knows and the gust its air data read now, held over
the horizon (`in_measured_air`; docs/physics.md, "Cones that are earned").
"""

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import dynamics as dyn
from .airframe import P_MAX_SPEED
from .flight import AutopilotCommand, command_row, command_rows, trim

if TYPE_CHECKING:
    from .algorithm_config import ManeuverStyle
    from .belief import OwnTrajectories

Floats = NDArray[np.float64]  # an array of floats

PRESENT_MOTION = 'present_motion'  # the one "maneuver" of an aircraft that does not cooperate
CONTINUE = 'continue'  # the command being flown, unchanged
RECOVERY = 'recovery'  # back to the original heading and altitude


def uncertainty_radius(dt: float | Floats, a: float, b: float) -> float | Floats:
    """Return the cone radius UD(dt) = a dt^2 + b dt, m (eq. 11); dt in s, a m/s^2, b m/s.

    The one home of eq. 11: dt a float or an array; plain Python that evaluation's kernels
    compile too (numba's on-disk cache is keyed on evaluation.py alone: after an edit here,
    tools/fwca deletes fwca_core/__pycache__/*.nbi; without it, delete them by hand).
    """
    return a * dt * dt + b * dt


def in_measured_air(params: NDArray[np.float64],
                    gust: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return an aircraft's parameter row in the gust (m/s, body FRD) its air data read now.

    The gust is held in body axes over the horizon: the turbulence's correlation times (its
    length scales over the airspeed) are longer than the horizon. Without it a prediction
    starts in other air than the aircraft flies in, and 'maintain', which takes the load factor
    of the moment, holds another one (in light turbulence half a g for the Aerosonde). In calm
    air (gust zero) the row itself is returned.
    """
    if not np.any(gust):
        return params
    out = params.copy()
    out[dyn.P_GUST_U:dyn.P_GUST_W + 1] = gust
    return out


@dataclass(frozen=True)
class PredictionRequest:
    """One trajectory to predict: start state (dynamics), airframe params, command row."""

    state: np.ndarray
    params: np.ndarray
    command: np.ndarray


def maneuver_request(state: Floats, params: Floats, command_now: Floats,
                     style: 'ManeuverStyle | None', cruise_speed: float) -> PredictionRequest:
    """Return the PredictionRequest of flying `style` from `state` (style None: keep flying).

    :param command_now: the command row being flown (for CONTINUE)
    :param style: an algorithm_config.ManeuverStyle, or None to continue the present command
    :param cruise_speed: m/s, the speed the autothrottle holds
    """
    if style is None:
        return PredictionRequest(state.copy(), params, command_now.copy())
    row, start = command_row(style_command(style), state, params, speed=cruise_speed)
    return PredictionRequest(start, params, row)


@lru_cache(maxsize=256)
def style_command(style: 'ManeuverStyle') -> AutopilotCommand:
    """Return the AutopilotCommand that flies a maneuver style."""
    return AutopilotCommand(mode='maneuver', bank_increment=style.bank_increment_rad,
                            load_factor=style.load_factor, maneuver=style.id,
                            flight_path_limit=style.flight_path_limit_rad)


def recovery_request(state: Floats, params: Floats, hold_row: Floats) -> PredictionRequest:
    """Return the PredictionRequest of going back to a hold command row (heading, altitude)."""
    command = AutopilotCommand(mode='hold')
    _, start = command_row(command, state, params)
    return PredictionRequest(start, params, hold_row.copy())


# m: how far a predicted point may lie from a fine integration of the same flight, over the
# horizon, for the airframe's substeps to do (inside the calm-air share of the smallest cone).
PREDICTION_TOLERANCE_M = 0.5
MAX_SUBSTEPS = 20  # the fine integration: 0.005 s at the paper's 0.1 s samples
TEST_SPEED_FRACTION = 0.85  # of the airframe's maximum speed: the fastest the campaigns draw
# (bank increment rad, load factor g) of the test flights: hard rolls and pulls, a push, a pull
TEST_MANEUVERS = ((-math.pi / 2, 5.0), (0.0, 5.0), (math.pi / 2, 5.0), (0.0, -0.5))


def prediction_substeps(params: Floats, step: float) -> int:
    """Return how many RK4 steps a prediction of this airframe takes per sample interval `step` s.

    The smallest count whose flights stay within PREDICTION_TOLERANCE_M of a MAX_SUBSTEPS
    integration, for a hold and TEST_MANEUVERS flown for 50 samples from level trim at sea level
    (the densest air, so the fastest modes) at TEST_SPEED_FRACTION of its maximum speed. RK4 at
    one step per 0.1 s sample holds the paper's UAV to 13 cm there; a small airframe's roll and
    pitch modes are too fast for it (the Aerosonde's fastest is about 220 1/s: 0.1 s steps
    diverge, and it takes 7).
    Calm air (the wind and gust entries do not change how fast the modes are); remembered per
    airframe.
    """
    calm = np.array(params, dtype=np.float64)
    calm[dyn.P_WIND_NORTH:] = 0.0
    # rounded: the lead's rest, (horizon - lead step) / (points - lead), is step to rounding
    return _substeps(calm.tobytes(), round(float(step), 9))


@lru_cache(maxsize=64)
def _substeps(calm_params: bytes, step: float) -> int:
    # a writable copy: numba compiles a read-only array (frombuffer's) as another signature
    params = np.frombuffer(calm_params, dtype=np.float64).copy()
    speed = TEST_SPEED_FRACTION * float(params[P_MAX_SPEED])
    level, hold = trim(params, [0.0, 0.0, 0.0], 0.0, speed)
    starts, rows = [level], [hold]
    for bank_increment, load_factor in TEST_MANEUVERS:
        row, start = command_row(AutopilotCommand(mode='maneuver', bank_increment=bank_increment,
                                                  load_factor=load_factor), level, params,
                                 speed=speed)
        starts.append(start)
        rows.append(row)
    states, commands = np.array(starts), np.array(rows)
    many = np.repeat(params[None], len(rows), axis=0)
    samples = 50

    def flown(substeps):
        fine = np.empty((len(rows), samples * substeps, 3))
        with np.errstate(all='ignore'):  # a step too long for the airframe overflows
            dyn.fly_positions(states.copy(), commands, many, step / substeps,
                              samples * substeps, fine)
        return fine[:, substeps - 1::substeps]

    reference = flown(MAX_SUBSTEPS)
    for substeps in range(1, MAX_SUBSTEPS):
        error = np.abs(flown(substeps) - reference).max()
        if np.isfinite(error) and error <= PREDICTION_TOLERANCE_M:
            return substeps
    return MAX_SUBSTEPS


def fly_samples(states: Floats, commands: Floats, param_rows: Sequence[Floats], step: float,
                points: int, out: Floats) -> None:
    """dynamics.fly_positions of every row, each airframe in its own prediction_substeps.

    states (N, STATE_SIZE) end at the last sample (in place), out (N, points, 3) m ENU;
    param_rows: each row's airframe parameters (an aircraft's requests share one array). Rows
    of one RK4 step per sample go through one call exactly as before; each other count, one more.
    """
    known: dict[int, int] = {}  # id of a parameter array -> its substeps
    for row in param_rows:
        if id(row) not in known:
            known[id(row)] = prediction_substeps(row, step)
    params = np.array(param_rows)
    counts = np.array([known[id(row)] for row in param_rows], dtype=np.int64)
    if (counts == 1).all():
        dyn.fly_positions(states, commands, params, step, points, out)
        return
    for substeps in np.unique(counts).tolist():
        rows = np.flatnonzero(counts == substeps)
        group = states[rows]
        fine = np.empty((len(rows), points * substeps, 3))
        dyn.fly_positions(group, commands[rows], params[rows], step / substeps,
                          points * substeps, fine)
        out[rows] = fine[:, substeps - 1::substeps]
        states[rows] = group


def predict(requests: Sequence[PredictionRequest], horizon: float, points: int) -> Floats:
    """Fly every request; return (R, points, 3) ENU positions, m, at dt = step ... horizon.

    All requests, of any number of aircraft, are integrated together.
    """
    if not requests:
        return np.zeros((0, points, 3))
    return _fly_rows(np.array([r.state for r in requests]),
                     np.array([r.command for r in requests]), [r.params for r in requests],
                     horizon, points)


def _fly_rows(states: Floats, commands: Floats, param_rows: Sequence[Floats], horizon: float,
              points: int) -> Floats:
    """Fly (R, STATE_SIZE) states with their command rows; return (R, points, 3) ENU, m."""
    out = np.empty((len(states), points, 3))
    fly_samples(states, commands, param_rows, horizon / points, points, out)
    return out


@dataclass(frozen=True)
class PredictionPlan:
    """One aircraft's trajectories to predict with a lead (`predict_with_lead`).

    present: the PredictionRequest of what it flies if nothing changes; rows: the trajectories
    in their output order, each None (the present flight), RECOVERY (back to `hold_row`) or a
    ManeuverStyle; cruise_speed: m/s, the speed the autothrottle holds.
    """

    present: PredictionRequest
    rows: list
    cruise_speed: float
    hold_row: np.ndarray


def predict_with_lead(plans: Sequence[PredictionPlan], horizon: float, points: int,
                      lead_points: int) -> list[Floats]:
    """Fly every plan; return one (rows, points, 3) ENU array, m, per plan.

    Each aircraft flies its present command for the first `lead_points` samples (clipped to
    0 ... points - 1); every row other than the present one starts there, from the state
    the present flight reaches: the options as flown when committed that much later. With
    lead_points 0 this is `predict` of the rows from the present state. Two compiled calls
    for all the aircraft: the lead, then every row.
    """
    if not plans:
        return []
    step = horizon / points
    lead = min(max(int(lead_points), 0), points - 1)
    states = np.array([plan.present.state for plan in plans])
    commands = np.array([plan.present.command for plan in plans])
    first = np.empty((len(plans), lead, 3))
    if lead:
        fly_samples(states, commands, [plan.present.params for plan in plans], step, lead,
                    first)
    start_states: list[Floats] = []  # every row's start state and command row, in output order
    command_rows_of: list[Floats] = []
    param_rows: list[Floats] = []
    for plan, reached in zip(plans, states):
        present = plan.present
        styles = [row for row in plan.rows if row is not None and not isinstance(row, str)]
        maneuvers = iter(zip(*command_rows([style_command(style) for style in styles], reached,
                                           present.params, speed=plan.cruise_speed)))
        for row in plan.rows:
            if row is None:
                start_states.append(reached)
                command_rows_of.append(present.command)
            elif isinstance(row, str):  # RECOVERY
                recovery = recovery_request(reached, present.params, plan.hold_row)
                start_states.append(recovery.state)
                command_rows_of.append(recovery.command)
            else:
                command, reset = next(maneuvers)
                start_states.append(reset)
                command_rows_of.append(command)
            param_rows.append(present.params)
    rest = _fly_rows(np.array(start_states), np.array(command_rows_of), param_rows,
                     horizon - lead * step, points - lead)
    out: list[Floats] = []
    start = 0
    for k, plan in enumerate(plans):
        rows = np.empty((len(plan.rows), points, 3))
        rows[:, :lead] = first[k]
        rows[:, lead:] = rest[start:start + len(plan.rows)]
        start += len(plan.rows)
        out.append(rows)
    return out


def present_motion(position: ArrayLike, velocity: ArrayLike, horizon: float,
                   points: int) -> Floats:
    """Return (1, points, 3): straight-line extrapolation of a non-cooperative aircraft, m ENU."""
    dt = np.arange(1, points + 1) * (horizon / points)
    return (np.asarray(position, dtype=float)[None, :]
            + dt[:, None] * np.asarray(velocity, dtype=float)[None, :])[None]


# ---- module 2 for one aircraft: what to predict, and keeping what was predicted ---------------
def requests_for(candidates: Iterable[str], active: str, styles: Mapping[str, 'ManeuverStyle'],
                 state: Floats, params: Floats, command_now: Floats, plan_row: Floats,
                 cruise_speed: float) -> list[PredictionRequest]:
    """Return the PredictionRequests of one aircraft now, from its dynamics state.

    The candidates (the active maneuver is predicted as it is being flown), then what the
    aircraft flies if nothing changes (when not active: its plan), or while active the recovery
    to the plan (`plan_row`), which decides when the conflict is over.

    :param styles: {maneuver id: algorithm_config.ManeuverStyle}
    """
    requests = [maneuver_request(state, params, command_now,
                                 None if style_id == active else styles[style_id], cruise_speed)
                for style_id in candidates]
    if active:
        requests.append(recovery_request(state, params, plan_row))
    else:
        requests.append(maneuver_request(state, params, command_now, None, cruise_speed))
    return requests


def keep_predictions(own: 'OwnTrajectories', time: float, candidates: Sequence[str], active: str,
                     positions: Floats) -> None:
    """Store predicted trajectories (R, K, 3) of `requests_for` in a belief.OwnTrajectories."""
    count = len(candidates)
    own.time = time
    own.positions = positions[:count]
    own.maneuvers = tuple(candidates)
    extra = positions[count:count + 1]
    if active:
        own.recovery = extra
        own.current = own.of(active)
    else:
        own.recovery = None
        own.current = extra
