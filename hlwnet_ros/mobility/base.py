"""The mobility-model interface: UE positions and velocities in a rectangular room.

Time-step semantics (shared by every model):

* :meth:`MobilityModel.step` advances every UE by one time step ``dt`` (``sc.step_s`` =
  10 ms unless given).
* After a step, :attr:`MobilityModel.velocities` is the *actual* displacement of that step
  divided by ``dt``: ``(pos[t+1] - pos[t]) / dt``, with wall reflections, waypoint snaps
  and flight ends included. It is the quantity the authors' code derives the MSNN speed
  and movement-direction inputs from, so it is kept exactly consistent with the positions.
* Before the first step, :attr:`~MobilityModel.velocities` is the velocity the model
  intends for its first step (nominal speed along the initial direction).
* :attr:`~MobilityModel.speeds` and :attr:`~MobilityModel.headings` are the norm and the
  angle ``atan2(vy, vx)`` in (-pi, pi] of those velocities. A UE that did not move gets
  the direction the model points it along instead (towards its waypoint, along its
  flight, or the Gauss-Markov heading of the step it stood still in), never NaN.

Each step binds new position and velocity arrays, read-only, so an array read before a
step stays a valid snapshot of that instant.
"""

import math
from abc import ABC, abstractmethod
from typing import ClassVar, Optional

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.scenario import Scenario


class MobilityModel(ABC):
    """A mobility model for ``n_ues`` UEs, vectorised over UEs, with its own generator.

    Subclasses set the initial state in ``__init__`` (then call :meth:`_start`) and
    implement :meth:`_advance` (one step) and :meth:`_directions` (intended headings).
    """

    name: ClassVar[str]
    """Name used by ``--mobility`` and :func:`~hlwnet_ros.mobility.make_mobility`."""
    summary: ClassVar[str]
    """One line for help texts."""

    def __init__(self, sc: Scenario, n_ues: int, rng: np.random.Generator):
        """Hold the scenario, the UE count and the generator; subclasses set the state."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f'rng must be a numpy.random.Generator, got {type(rng).__name__}')
        self.scenario = sc
        self.n_ues = n_ues
        self.rng = rng
        self.bounds = np.array([sc.room_length_m, sc.room_width_m])
        """(2,) room extent (L, W), metres."""
        self.time_s = 0.0
        """Simulated time since the start, seconds."""
        self._pos = np.empty((n_ues, 2))
        self._vel = np.empty((n_ues, 2))
        self._speeds: Optional[np.ndarray] = None
        self._headings: Optional[np.ndarray] = None

    # --- state read by the engine ---------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        """(N, 2) UE positions, metres (read-only; replaced, not mutated, by a step)."""
        return self._pos

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) velocities over the last step, m/s (see the module docstring)."""
        return self._vel

    @property
    def speeds(self) -> np.ndarray:
        """(N,) speeds over the last step, m/s: the norm of :attr:`velocities`."""
        if self._speeds is None:
            self._speeds = np.hypot(self._vel[:, 0], self._vel[:, 1])
        return self._speeds

    @property
    def headings(self) -> np.ndarray:
        """(N,) directions of motion, radians in (-pi, pi]; see the module docstring."""
        if self._headings is None:
            moving = self.speeds > 0.0
            angles = np.arctan2(self._vel[:, 1], self._vel[:, 0])
            self._headings = angles if moving.all() else np.where(
                moving, angles, self._directions())
        return self._headings

    # --- advancing ------------------------------------------------------------------
    def step(self, dt: Optional[float] = None) -> None:
        """Advance every UE by ``dt`` seconds (default ``scenario.step_s``).

        Raises:
            ConfigError: ``dt`` is not a positive finite number.
        """
        if dt is None:
            dt = self.scenario.step_s
        elif not (isinstance(dt, (int, float)) and 0.0 < dt < math.inf):
            raise ConfigError(f'mobility step dt must be a positive number of seconds, '
                              f'got {dt!r}')
        new_pos = self._advance(float(dt))
        self._vel = new_pos - self._pos
        self._vel /= dt
        self._pos = new_pos
        self._freeze()
        self.time_s += dt

    def trace(self, n_steps: int, dt: Optional[float] = None) -> np.ndarray:
        """Record ``n_steps`` steps: (n_steps + 1, N, 2) positions, the current one first.

        Raises:
            ConfigError: ``n_steps`` is not an integer >= 0 (or ``dt`` is bad).
        """
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) \
                or n_steps < 0:
            raise ConfigError(f'n_steps must be an integer >= 0, got {n_steps!r}')
        out = np.empty((n_steps + 1, self.n_ues, 2))
        out[0] = self._pos
        for k in range(1, n_steps + 1):
            self.step(dt)
            out[k] = self._pos
        return out

    # --- for subclasses -------------------------------------------------------------
    def _start(self, positions: np.ndarray, nominal_speeds: np.ndarray) -> None:
        """Set the initial state: positions and the velocity intended for the first step."""
        self._pos = np.array(positions, dtype=float)
        angles = self._directions()
        self._vel = nominal_speeds[:, None] * np.stack([np.cos(angles), np.sin(angles)], 1)
        self._freeze()

    def _freeze(self) -> None:
        self._pos.flags.writeable = False
        self._vel.flags.writeable = False
        self._speeds = None
        self._headings = None

    def _uniform_positions(self, n: int) -> np.ndarray:
        """(n, 2) positions drawn uniformly in the room."""
        return self.rng.random((n, 2)) * self.bounds

    @abstractmethod
    def _advance(self, dt: float) -> np.ndarray:
        """Return the (N, 2) positions one step of ``dt`` seconds later (a new array)."""

    @abstractmethod
    def _directions(self) -> np.ndarray:
        """(N,) angles, radians, the model would move each UE along next."""
