"""Per-UE speeds: the paper's discrete evaluation law and uniform speed ranges.

In the authors' evaluation scripts (MODEL.md §5) a run with average speed v̄ gives every UE
one speed drawn i.i.d. from ``np.linspace(0.1, 2 v̄, 20 v̄)`` m/s, i.e. {0.1, 0.2, ..., 2 v̄}
for integer v̄, kept for the whole run. The mean of that set is v̄ + 0.05 m/s, not v̄: the
grid starts at 0.1 instead of 0. The MSNN label collection instead draws speeds uniformly
from a range such as (0, 10] m/s.
"""

import math

import numpy as np

from hlwnet_ros.errors import ConfigError

MAX_MEAN_SPEED_MPS = 5.0  # m/s, upper end of --speed (the paper's evaluation range)
SPEED_GRID_STEP_MPS = 0.1  # m/s, spacing and first value of the evaluation speed grid


def validate_mean_speed(mean_speed_mps, name: str = '--speed') -> float:
    """Check an average UE speed v̄ and return it as a float.

    Args:
        mean_speed_mps: the average speed v̄, m/s.
        name: the flag or field to name in the error message.

    Returns:
        ``float(mean_speed_mps)``.

    Raises:
        ConfigError: v̄ is not a finite number in (0, 5] m/s.
    """
    if isinstance(mean_speed_mps, bool) or not isinstance(mean_speed_mps, (int, float)):
        raise ConfigError(f'{name} must be a number of m/s in (0, {MAX_MEAN_SPEED_MPS}], '
                          f'got {mean_speed_mps!r}')
    value = float(mean_speed_mps)
    if not (math.isfinite(value) and 0.0 < value <= MAX_MEAN_SPEED_MPS):
        raise ConfigError(f'{name} = {mean_speed_mps!r} m/s is out of range '
                          f'(0, {MAX_MEAN_SPEED_MPS}]')
    return value


def speed_grid(mean_speed_mps: float) -> np.ndarray:
    """Return the discrete speeds a UE can get for average speed v̄, m/s.

    ``np.linspace(0.1, 2 v̄, round(20 v̄))`` (the authors' form; exactly {0.1, ..., 2 v̄} for
    integer v̄), rounding halves up. Below v̄ = 0.075 m/s the grid would have fewer than two
    points, so every UE gets v̄ itself.

    Raises:
        ConfigError: v̄ is out of (0, 5] m/s.
    """
    v_mean = validate_mean_speed(mean_speed_mps)
    n_values = math.floor(2.0 * v_mean / SPEED_GRID_STEP_MPS + 0.5)
    if n_values < 2:
        return np.array([v_mean])
    return np.linspace(SPEED_GRID_STEP_MPS, 2.0 * v_mean, n_values)


def draw_speeds(mean_speed_mps: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """Draw each of ``n`` UEs a speed i.i.d. uniformly from :func:`speed_grid`.

    Args:
        mean_speed_mps: the average speed v̄ (``--speed``), m/s, in (0, 5].
        n: number of UEs.
        rng: the generator to draw from.

    Returns:
        (n,) speeds, m/s.

    Raises:
        ConfigError: v̄ is out of range or ``n`` is negative.
    """
    grid = speed_grid(mean_speed_mps)
    return grid[rng.integers(0, grid.size, size=_check_count(n))]


def draw_uniform_speeds(speed_range, n: int, rng: np.random.Generator) -> np.ndarray:
    """Draw ``n`` speeds uniformly from the half-open range (lo, hi] m/s.

    The interval is open at ``lo`` so that ``(0, 10)`` never yields a UE that stands still
    forever.

    Raises:
        ConfigError: the range is malformed (see :func:`validate_speed_range`).
    """
    lo, hi = validate_speed_range(speed_range)
    return hi - (hi - lo) * rng.random(_check_count(n))


def draw_stationary_speeds(speed_range, n: int, rng: np.random.Generator) -> np.ndarray:
    """Draw ``n`` speeds from the time-stationary law of per-leg uniform speeds.

    A random-waypoint UE that draws U(lo, hi) at every leg spends time in proportion to
    1/v at speed v, so the speed seen at a random instant has density ∝ 1/v on [lo, hi]:
    ``lo * (hi/lo)**U`` (pymobility's ``initial_speed``). No such law exists for lo = 0;
    there the uniform draw of :func:`draw_uniform_speeds` is used instead.

    Raises:
        ConfigError: the range is malformed (see :func:`validate_speed_range`).
    """
    lo, hi = validate_speed_range(speed_range)
    if lo == 0.0:
        return draw_uniform_speeds((lo, hi), n, rng)
    return lo * (hi / lo) ** rng.random(_check_count(n))


def validate_speed_range(speed_range) -> tuple:
    """Check a ``(lo, hi)`` speed range, m/s, and return it as two floats.

    Raises:
        ConfigError: not two finite numbers with 0 <= lo <= hi and hi > 0.
    """
    try:
        lo, hi = (float(v) for v in speed_range)
    except (TypeError, ValueError):
        raise ConfigError(f'speed_range must be two numbers (lo, hi) in m/s, '
                          f'got {speed_range!r}') from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi and hi > 0.0):
        raise ConfigError(f'speed_range = {speed_range!r} must satisfy 0 <= lo <= hi, hi > 0 '
                          f'(m/s)')
    return lo, hi


def validate_speeds(speeds_mps, n: int) -> np.ndarray:
    """Check per-UE speeds and return them as a fresh (n,) float array, m/s.

    Raises:
        ConfigError: wrong shape, or a speed that is negative or not finite.
    """
    try:
        speeds = np.array(speeds_mps, dtype=float, copy=True)
    except (TypeError, ValueError):
        raise ConfigError(f'speeds_mps must be numbers (m/s), got {speeds_mps!r}') from None
    if speeds.shape != (n,):
        raise ConfigError(f'speeds_mps must have shape ({n},) (one speed per UE), '
                          f'got {speeds.shape}')
    if not np.all(np.isfinite(speeds) & (speeds >= 0.0)):
        raise ConfigError('speeds_mps must be finite and >= 0 m/s')
    return speeds


def resolve_speeds(n: int, rng: np.random.Generator, speeds_mps=None,
                   speed_range=None) -> np.ndarray:
    """Return each UE's constant speed, m/s: ``speeds_mps`` as given, or uniform in ``speed_range``.

    Raises:
        ConfigError: both or neither are given, or the one given is malformed.
    """
    if (speeds_mps is None) == (speed_range is None):
        raise ConfigError('give exactly one of speeds_mps (one speed per UE, m/s) or '
                          'speed_range ((lo, hi) m/s)')
    if speeds_mps is not None:
        return validate_speeds(speeds_mps, n)
    return draw_uniform_speeds(speed_range, n, rng)


def _check_count(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ConfigError(f'number of UEs must be an integer >= 0, got {n!r}')
    return int(n)
