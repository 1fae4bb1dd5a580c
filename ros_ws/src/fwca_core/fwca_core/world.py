"""The simulated world: every aircraft of a scenario, integrated together on one timeline.

Pure Python + numpy; the ROS `world` node and the in-process engine both drive this class, so
both fly the same air: the scenario's steady wind, its scripted gusts and its Dryden turbulence
(wind.py, drawn from the run's seed per aircraft and step), set into every aircraft's parameters
before each step. Each aircraft flies its true airframe (the nominal with the scenario's
mismatch); agents predict with the nominal one in the steady wind (`nominal_params`).
"""

from dataclasses import dataclass
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from . import dynamics as dyn
from .airframe import (
    Airframe,
    airframe_path,
    load_airframe,
    P_GUST_U,
    P_GUST_W,
    P_WIND_DOWN,
    P_WIND_NORTH,
    P_WING_SPAN,
    PARAMETER_COUNT,
)
from .flight import AutopilotCommand, command_row, hold_command_of, trim, truth_enu
from .strategies.base import AircraftSetup
from .wind import Turbulence

if TYPE_CHECKING:
    from .scenario import Scenario

DEFAULT_STEP = 0.01  # s: integration step of the world


@dataclass(frozen=True)
class Truth:
    """True state of every aircraft at one instant: arrays of shape (N, ...), ENU/FLU, SI."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    orientation: np.ndarray  # quaternion x, y, z, w: body FLU -> map ENU
    angular_velocity: np.ndarray  # rad/s, body FLU
    outputs: np.ndarray  # dynamics.Y_* columns


class World:
    """Integrates all aircraft of a scenario with a fixed step and applies their commands.

    :param scenario: a loaded fwca_core.scenario.Scenario
    :param config_dir: where config/airframes/ lives
    :param step: integration step, s
    :param seed: seed of the turbulence draws (None: the scenario's datalink seed)
    """

    def __init__(self, scenario: 'Scenario', config_dir: str | Path,
                 step: float = DEFAULT_STEP, seed: int | None = None) -> None:
        self.scenario = scenario
        self.ids = [spec.id for spec in scenario.aircraft]
        self.index = {aircraft_id: i for i, aircraft_id in enumerate(self.ids)}
        self.step_size = float(step)
        self.steps_taken = 0
        self.airframes: dict[str, Airframe] = {}
        count = len(scenario.aircraft)
        self.states = np.zeros((count, dyn.STATE_SIZE))
        self.commands = np.zeros((count, dyn.COMMAND_SIZE))
        self.params = np.zeros((count, PARAMETER_COUNT))  # the true airframes, in the air now
        self.nominal_params = np.zeros((count, PARAMETER_COUNT))  # what agents predict with
        self.cruise_speed = np.zeros(count)
        self.active_maneuver = [''] * count
        self.wind = scenario.wind
        steady = np.array(self.wind.steady_ned)
        for i, spec in enumerate(scenario.aircraft):
            nominal = self._airframe(config_dir, spec.type).vector
            self.params[i] = spec.mismatch.applied(nominal)
            self.states[i], self.commands[i] = trim(
                self.params[i], spec.position_enu, math.radians(spec.heading_deg), spec.speed,
                spec.climb_rate, math.radians(spec.bank_deg))
            self.states[i] = in_steady_wind(self.states[i], steady)
            self.nominal_params[i] = with_steady_wind(nominal, steady)
            self.params[i] = with_steady_wind(self.params[i], steady)
            self.cruise_speed[i] = self.commands[i, dyn.C_SPEED]
        self.turbulence = None
        if self.wind.turbulence is not None:
            self.turbulence = Turbulence(
                self.wind.turbulence, self.ids, [spec.position_enu[2] for spec in
                                                 scenario.aircraft],
                self.cruise_speed, scenario.datalink.seed if seed is None else seed,
                self.step_size)
        # The parameters always hold the air of the step about to be flown, so a command applied
        # now (a 'maintain' takes the present load factor) sees the same air in every transport.
        self._set_air()
        self.initial_commands = self.commands.copy()
        self.plans = self.commands.copy()  # hold rows: course and altitude each aircraft plans
        # Scripted pilot inputs, applied when simulated time reaches them: (step, index, heading).
        self._events = sorted(
            (round(event.t / self.step_size), i, math.radians(event.heading_deg))
            for i, spec in enumerate(scenario.aircraft) for event in spec.events)

    def _airframe(self, config_dir, airframe_type):
        if airframe_type not in self.airframes:
            self.airframes[airframe_type] = load_airframe(airframe_path(config_dir, airframe_type))
        return self.airframes[airframe_type]

    @property
    def time(self) -> float:
        """Simulated time, s (an integer count of steps, so it never drifts)."""
        return self.steps_taken * self.step_size

    def apply_command(self, aircraft_id: str, command: AutopilotCommand) -> None:
        """Make one aircraft fly an AutopilotCommand from now on."""
        i = self.index[aircraft_id]
        row, self.states[i] = command_row(command, self.states[i], self.params[i],
                                          speed=self.cruise_speed[i])
        if command.mode == 'hold' and not command.hold_climb and command.altitude == 0.0:
            # A hold without an altitude keeps the scenario's climb angle or altitude.
            row[dyn.C_ALTITUDE] = self.initial_commands[i, dyn.C_ALTITUDE]
            row[dyn.C_FLIGHT_PATH] = self.initial_commands[i, dyn.C_FLIGHT_PATH]
            row[dyn.C_HOLD_CLIMB] = self.initial_commands[i, dyn.C_HOLD_CLIMB]
        self.commands[i] = row
        self.active_maneuver[i] = command.maneuver if command.mode == 'maneuver' else ''

    def plan(self, aircraft_id: str) -> AutopilotCommand:
        """Return the AutopilotCommand 'hold' of the aircraft's plan (course and altitude now).

        The plan is the scenario's initial course, changed by its scripted events; avoidance
        recovers to it.
        """
        return hold_command_of(self.plans[self.index[aircraft_id]])

    @property
    def wing_spans(self) -> NDArray[np.float64]:
        """Every aircraft's wing span, m."""
        return self.params[:, P_WING_SPAN]

    def _apply_due_events(self):
        while self._events and self._events[0][0] <= self.steps_taken:
            _, i, heading = self._events.pop(0)
            self.plans[i, dyn.C_HEADING] = heading
            # A scripted course change waits while the aircraft maneuvers: avoidance comes
            # first, and recovers to the changed plan.
            if self.commands[i, dyn.C_MODE] == dyn.MODE_HOLD:
                self.apply_command(self.ids[i], self.plan(self.ids[i]))

    def _set_air(self):
        """Put the air of step `steps_taken`, the next to be flown, into every parameter row."""
        if self.wind.gusts:
            self.params[:, P_WIND_NORTH:P_WIND_DOWN + 1] = np.add(
                self.wind.steady_ned, self.wind.gusts_ned(self.time))
        if self.turbulence is not None:
            self.params[:, P_GUST_U:P_GUST_W + 1] = self.turbulence.velocities(self.steps_taken)

    def advance(self, steps: int = 1) -> None:
        """Integrate `steps` fixed steps, applying scripted events at their times."""
        for _ in range(steps):
            self._apply_due_events()
            dyn.step_rk4(self.states, self.commands, self.params, self.step_size, 1)
            self.steps_taken += 1
            self._set_air()
        self._apply_due_events()

    def truth(self) -> Truth:
        """Return the Truth of all aircraft now (velocity over the ground; airspeed the air's)."""
        position, velocity, orientation, rates = truth_enu(self.states)
        outputs = dyn.outputs(self.states, self.commands, self.params)
        return Truth(self.time, position, velocity, orientation, rates, outputs)


def with_steady_wind(params: np.ndarray, wind_ned) -> np.ndarray:
    """Return a copy of a parameter row with a steady wind (north, east, down, m/s) and no gust."""
    out = np.array(params, dtype=np.float64)
    out[P_WIND_NORTH:P_WIND_DOWN + 1] = wind_ned
    out[P_GUST_U:P_GUST_W + 1] = 0.0
    return out


def in_steady_wind(state: np.ndarray, wind_ned) -> np.ndarray:
    """Return a trimmed calm-air state moving with a steady wind: the same flight through the air.

    The state's velocity is over the ground, so the air's (body axes: R^T wind) is added to it.
    """
    out = np.array(state, dtype=np.float64)
    if not any(wind_ned):
        return out
    rotation = np.reshape(dyn.rotation_ned_from_frd(*out[dyn.X_Q0:dyn.X_Q3 + 1]), (3, 3))
    out[dyn.X_U:dyn.X_W + 1] += rotation.T @ np.asarray(wind_ned, dtype=float)
    return out


def aircraft_setup(scenario: 'Scenario', config_dir: str | Path, aircraft_id: str,
                   dsd: float) -> AircraftSetup:
    """Return the strategies.AircraftSetup of one aircraft, as World would set it up.

    What an agent needs of its own aircraft at start-up (its nominal airframe in the steady
    wind, cruise speed, span), without building the whole world. Raise KeyError for an id the
    scenario does not have.
    """
    spec = {s.id: s for s in scenario.aircraft}[aircraft_id]
    nominal = np.array(load_airframe(airframe_path(config_dir, spec.type)).vector, dtype=float)
    _, command = trim(spec.mismatch.applied(nominal), spec.position_enu,
                      math.radians(spec.heading_deg), spec.speed, spec.climb_rate,
                      math.radians(spec.bank_deg))
    params = with_steady_wind(nominal, scenario.wind.steady_ned)
    return AircraftSetup(aircraft_id, params, float(command[dyn.C_SPEED]),
                         float(params[P_WING_SPAN]), dsd)
