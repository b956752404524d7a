"""Random walk mobility: fixed-length flights in random directions, reflected at the walls."""

import math
from typing import Optional

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.mobility.base import MobilityModel
from hlwnet_ros.mobility.speeds import resolve_speeds
from hlwnet_ros.mobility.walls import any_outside, reflect_into_room
from hlwnet_ros.scenario import Scenario

#: How a new flight direction is drawn.
DIRECTION_LAWS = ('uniform', 'pymobility')
FLIGHT_END_TOLERANCE_M = 1e-9  # m; absorbs round-off in the summed step lengths


class RandomWalk(MobilityModel):
    """Random walk as in pymobility's ``random_walk(velocity=v, distance=20)`` (MODEL.md §5).

    * Each UE moves at its constant speed (``speeds_mps``, or one uniform draw from
      ``speed_range``) along a straight flight of ``sc.random_walk_flight_m`` metres
      (20 m), then turns to a new direction. As in pymobility a flight ends with the
      step that completes its length (it can be up to one step longer) and the next
      flight starts afresh.
    * **Direction law.** ``direction_law='uniform'`` (the default; a scenario field
      ``random_walk_direction``, if present, gives the default) draws a uniform angle
      in [0, 2π): an isotropic walk. ``'pymobility'`` is the authors' law,
      normalise(U(0, 1) - 0.5 per axis), which favours the diagonals (the angle density
      at 45° is twice the one along the axes and π/2 times the uniform one).
    * **Walls.** A UE that crosses a wall is mirrored back into the room and the
      direction component normal to that wall changes sign; the flight goes on.
    * UEs start uniformly in the room at the start of a full flight.
    """

    name = 'random-walk'
    summary = 'random walk: 20 m flights in random directions, wall reflection'

    def __init__(self, sc: Scenario, n_ues: int, rng: np.random.Generator,
                 speeds_mps=None, speed_range=None, direction_law: Optional[str] = None):
        """Draw speeds, positions and first flights; see ``make_mobility``."""
        super().__init__(sc, n_ues, rng)
        if direction_law is None:
            # A scenario field of this name, once it exists, picks the law.
            direction_law = getattr(sc, 'random_walk_direction', 'uniform')
        if direction_law not in DIRECTION_LAWS:
            raise ConfigError(f'direction_law must be one of {", ".join(DIRECTION_LAWS)}; '
                              f'got {direction_law!r}')
        self.direction_law = direction_law
        self.flight_m = sc.random_walk_flight_m
        self._speed = resolve_speeds(n_ues, rng, speeds_mps, speed_range)
        if n_ues and self._speed.max() * sc.step_s > self.flight_m:
            raise ConfigError(f'random_walk_flight_m = {self.flight_m} m is shorter than one '
                              f'step at {self._speed.max():g} m/s; it must be at least '
                              f'speed x step_s')
        positions = self._uniform_positions(n_ues)
        self._unit = self._draw_directions(n_ues)
        self._remaining_m = np.full(n_ues, self.flight_m)
        self._start(positions, self._speed)

    def _draw_directions(self, n: int) -> np.ndarray:
        """(n, 2) unit vectors of new flights."""
        if self.direction_law == 'uniform':
            angle = self.rng.uniform(0.0, 2.0 * math.pi, n)
            return np.column_stack((np.cos(angle), np.sin(angle)))
        raw = self.rng.random((n, 2)) - 0.5
        return raw / np.linalg.norm(raw, axis=1, keepdims=True)

    def _advance(self, dt: float) -> np.ndarray:
        travel = self._speed * dt
        new_pos = self._pos + self._unit * travel[:, None]
        if any_outside(new_pos, self.bounds):
            new_pos, flipped = reflect_into_room(new_pos, self.bounds)
            self._unit = np.where(flipped, -self._unit, self._unit)
        self._remaining_m -= travel
        ended = self._remaining_m <= FLIGHT_END_TOLERANCE_M
        if ended.any():
            ues = np.flatnonzero(ended)
            self._unit[ues] = self._draw_directions(ues.size)
            self._remaining_m[ues] = self.flight_m
        return new_pos

    def _directions(self) -> np.ndarray:
        return np.arctan2(self._unit[:, 1], self._unit[:, 0])
