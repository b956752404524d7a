"""Random waypoint (RWP) mobility started in its stationary distribution, without pauses."""

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.mobility.base import MobilityModel
from hlwnet_ros.mobility.speeds import (draw_stationary_speeds, draw_uniform_speeds,
                                        resolve_speeds, validate_speed_range)
from hlwnet_ros.scenario import Scenario


class RandomWaypoint(MobilityModel):
    """Straight legs at constant speed between waypoints drawn uniformly in the room.

    Follows pymobility's ``RandomWaypoint(init_stationary=True, wt_max=None)`` as the
    authors called it (MODEL.md §5):

    * **Initial state (stationary law).** A leg (start, end) is drawn with both ends
      uniform in the room and accepted with probability length / room diagonal (the
      Navidi-Camp rejection pymobility uses, which length-biases the legs as the time
      average does); the UE starts a U(0, 1) fraction of the way along it, heading for the
      end. pymobility draws that fraction per axis, which puts the UE off its leg; here
      it is one fraction, so the UE lies on the segment (the exact stationary law).
    * **Speeds.** ``sc.rwp_speed == 'constant'``: each UE keeps its speed (``speeds_mps``,
      or one uniform draw from ``speed_range``) on every leg. ``'per-leg'``: a new speed
      U(lo, hi] at every waypoint (the MSNN label collection, (0, 10] m/s); the initial
      speed follows the stationary 1/v law (see
      :func:`~hlwnet_ros.mobility.speeds.draw_stationary_speeds`).
    * **Arrival.** A UE whose waypoint is within this step's travel (d <= v dt) lands
      exactly on it (that step is shorter than v dt), draws its next waypoint and goes on
      from there at the next step. There is no pause.
    """

    name = 'rwp'
    summary = 'random waypoint: uniform waypoints, straight legs, no pause (stationary start)'

    def __init__(self, sc: Scenario, n_ues: int, rng: np.random.Generator,
                 speeds_mps=None, speed_range=None):
        """Draw speeds and stationary legs; see :func:`~hlwnet_ros.mobility.make_mobility`."""
        super().__init__(sc, n_ues, rng)
        self.per_leg = sc.rwp_speed == 'per-leg'
        self.speed_range = None
        if self.per_leg:
            if speed_range is None or speeds_mps is not None:
                raise ConfigError("rwp_speed = 'per-leg' draws a new speed at every waypoint "
                                  "and needs speed_range (lo, hi) m/s, not per-UE speeds")
            self.speed_range = validate_speed_range(speed_range)
            self._speed = draw_stationary_speeds(self.speed_range, n_ues, rng)
        else:
            self._speed = resolve_speeds(n_ues, rng, speeds_mps, speed_range)
        start, self._waypoints = self._stationary_legs(n_ues)
        along = rng.random(n_ues)[:, None]
        self._start(start + along * (self._waypoints - start), self._speed)

    @property
    def waypoints(self) -> np.ndarray:
        """(N, 2) the waypoint each UE is heading for, metres (a copy)."""
        return self._waypoints.copy()

    @property
    def nominal_speeds(self) -> np.ndarray:
        """(N,) the speed of each UE's current leg, m/s (a copy)."""
        return self._speed.copy()

    def _stationary_legs(self, n: int) -> tuple:
        """(start, end) of n legs with density proportional to their length."""
        start = np.empty((n, 2))
        end = np.empty((n, 2))
        diagonal = float(np.hypot(*self.bounds))
        pending = np.arange(n)
        while pending.size:
            a = self._uniform_positions(pending.size)
            b = self._uniform_positions(pending.size)
            length = np.hypot(*(b - a).T)
            accept = self.rng.random(pending.size) * diagonal < length
            start[pending[accept]] = a[accept]
            end[pending[accept]] = b[accept]
            pending = pending[~accept]
        return start, end

    def _advance(self, dt: float) -> np.ndarray:
        delta = self._waypoints - self._pos
        distance = np.hypot(delta[:, 0], delta[:, 1])
        travel = self._speed * dt
        arrived = distance <= travel
        fraction = np.minimum(travel / np.maximum(distance, 1e-300), 1.0)
        new_pos = self._pos + delta * fraction[:, None]
        if arrived.any():
            self._next_leg(np.flatnonzero(arrived), new_pos)
        return new_pos

    def _next_leg(self, ues: np.ndarray, new_pos: np.ndarray) -> None:
        """Snap the arrived UEs onto their waypoints and give them the next leg."""
        new_pos[ues] = self._waypoints[ues]
        self._waypoints[ues] = self._uniform_positions(ues.size)
        if self.per_leg:
            self._speed[ues] = draw_uniform_speeds(self.speed_range, ues.size, self.rng)

    def _directions(self) -> np.ndarray:
        delta = self._waypoints - self._pos
        return np.arctan2(delta[:, 1], delta[:, 0])
