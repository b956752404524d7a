"""Gauss-Markov mobility: speed and heading as first-order autoregressive processes."""

import math

import numpy as np

from hlwnet_ros.mobility.base import MobilityModel
from hlwnet_ros.mobility.speeds import resolve_speeds
from hlwnet_ros.mobility.walls import any_outside, reflect_into_room
from hlwnet_ros.scenario import Scenario

TWO_PI = 2.0 * math.pi  # rad
NOISE_BLOCK_STEPS = 256  # steps of AR noise drawn per generator call
NOISE_BLOCK_VALUES = 1 << 17  # cap on the block size (x2 rows x 8 B: 2 MiB)


class GaussMarkov(MobilityModel):
    """Gauss-Markov mobility as in pymobility's ``gauss_markov`` (MODEL.md §5).

    Every step moves each UE by ``max(v, 0) * dt`` along heading θ, reflects it at the
    walls, then updates (α = ``sc.gauss_markov_alpha``)::

        v <- α v + (1 - α) v̄ + sqrt(1 - α²) σ_v N(0, 1)
        θ <- α θ + (1 - α) θ̄ + sqrt(1 - α²) σ_θ N(0, 1)

    * v̄ is the UE's own speed (``speeds_mps``, or one uniform draw from ``speed_range``);
      σ_v = ``sc.gauss_markov_speed_std_mps``, σ_θ = ``sc.gauss_markov_heading_std_rad``.
      α and both σ act per step of ``sc.step_s``: the process updates once per
      :meth:`step` call, whatever ``dt`` is.
    * v starts at v̄, θ and the mean heading θ̄ at the same U(0, 2π) draw, and the position
      uniformly in the room.
    * v is a latent process that may go negative; the UE then stands still (speeds stay
      >= 0; pymobility would move it backwards). So the mean actual speed exceeds v̄ when
      v̄ is not large against σ_v (about 0.45 m/s for v̄ = 0.1, σ_v = 1 m/s).
    * A wall crossing on x maps θ -> π - θ and on y θ -> -θ, for θ̄ as well, so the UE
      keeps drifting along the mirrored mean direction. Both maps commute with the AR
      update, so the process runs in unmirrored coordinates φ (mean φ̄ fixed) and each UE
      carries two signs, one per axis, that a bounce toggles: the direction of motion is
      (s_x cos φ, s_y sin φ). This is the same process in law (the noise is symmetric)
      at a fraction of the cost.
    """

    name = 'gauss-markov'
    summary = 'Gauss-Markov: autoregressive speed and heading (alpha 0.8), wall reflection'

    def __init__(self, sc: Scenario, n_ues: int, rng: np.random.Generator,
                 speeds_mps=None, speed_range=None):
        """Draw mean speeds, positions and headings; see ``make_mobility``."""
        super().__init__(sc, n_ues, rng)
        self.mean_speeds = resolve_speeds(n_ues, rng, speeds_mps, speed_range)
        """(N,) each UE's mean speed v̄, m/s."""
        self.alpha = sc.gauss_markov_alpha
        innovation = math.sqrt(1.0 - self.alpha ** 2)
        # Per-row noise scale of the AR state: speed (m/s), heading (rad).
        self._noise_scale = innovation * np.array([[sc.gauss_markov_speed_std_mps],
                                                   [sc.gauss_markov_heading_std_rad]])
        theta = rng.uniform(0.0, TWO_PI, n_ues)
        # AR state, rows: latent speed v (m/s), unmirrored heading φ (rad); and its constant
        # drift (1 - α) x (v̄, φ̄).
        self._state = np.stack((self.mean_speeds, theta))
        self._pull = (1.0 - self.alpha) * self._state
        self._signs = np.ones((n_ues, 2))  # mirror signs (s_x, s_y) of the direction
        # Drift plus noise of the AR update, drawn for a block of steps at a time.
        self._block_steps = max(1, min(NOISE_BLOCK_STEPS, NOISE_BLOCK_VALUES // max(n_ues, 1)))
        self._drift = np.empty((0, 2, n_ues))
        self._drift_used = 0
        self._pointing = self._unit_vectors(theta)
        self._start(self._uniform_positions(n_ues), self.mean_speeds)

    def _advance(self, dt: float) -> np.ndarray:
        speed, phi = self._state
        travel = np.maximum(speed, 0.0) * dt
        self._pointing = self._unit_vectors(phi)
        new_pos = self._pointing * travel[:, None]
        new_pos += self._pos
        if any_outside(new_pos, self.bounds):
            new_pos, flipped = reflect_into_room(new_pos, self.bounds)
            self._signs[flipped] *= -1.0
        if self._drift_used == len(self._drift):
            self._draw_drift()
        state = self.alpha * self._state
        state += self._drift[self._drift_used]
        self._drift_used += 1
        self._state = state
        return new_pos

    def _draw_drift(self) -> None:
        """Draw (1 - α) x mean + noise for the next block of steps (one call, not one per step)."""
        noise = self.rng.standard_normal((self._block_steps, 2, self.n_ues))
        noise *= self._noise_scale
        noise += self._pull
        self._drift = noise
        self._drift_used = 0

    def _unit_vectors(self, phi: np.ndarray) -> np.ndarray:
        """(N, 2) mirrored unit vectors (s_x cos φ, s_y sin φ)."""
        unit = np.empty((self.n_ues, 2))
        np.cos(phi, out=unit[:, 0])
        np.sin(phi, out=unit[:, 1])
        unit *= self._signs
        return unit

    def _directions(self) -> np.ndarray:
        # The direction the last step pointed along (the first step's before any step).
        return np.arctan2(self._pointing[:, 1], self._pointing[:, 0])
