"""Build a mobility model by its ``--mobility`` name."""

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.mobility.base import MobilityModel
from hlwnet_ros.mobility.gauss_markov import GaussMarkov
from hlwnet_ros.mobility.random_walk import RandomWalk
from hlwnet_ros.mobility.random_waypoint import RandomWaypoint
from hlwnet_ros.scenario import Scenario

_MODELS = {cls.name: cls for cls in (RandomWaypoint, GaussMarkov, RandomWalk)}

#: The names ``--mobility`` accepts, in help order.
MOBILITY_MODELS = tuple(_MODELS)


def make_mobility(name: str, sc: Scenario, n_ues: int, rng: np.random.Generator,
                  speeds_mps=None, speed_range=None) -> MobilityModel:
    """Build the mobility model ``name`` for ``n_ues`` UEs in the room of ``sc``.

    Args:
        name: one of :data:`MOBILITY_MODELS` (``'rwp'``, ``'gauss-markov'``,
            ``'random-walk'``).
        sc: the scenario (room size, step, model constants).
        n_ues: number of UEs, >= 1.
        rng: the model's own generator (it also draws any speeds).
        speeds_mps: (N,) each UE's speed, m/s (e.g. from
            :func:`~hlwnet_ros.mobility.speeds.draw_speeds`); or
        speed_range: ``(lo, hi)`` m/s to draw speeds uniformly from (lo, hi] instead:
            once per UE, or at every waypoint for RWP with ``sc.rwp_speed == 'per-leg'``.

    Raises:
        ConfigError: unknown name, bad UE count, or bad or missing speeds.
    """
    if name not in _MODELS:
        raise ConfigError(f'--mobility must be one of {", ".join(MOBILITY_MODELS)}; '
                          f'got {name!r}')
    if isinstance(n_ues, bool) or not isinstance(n_ues, (int, np.integer)) or n_ues < 1:
        raise ConfigError(f'number of UEs (--ues) must be an integer >= 1, got {n_ues!r}')
    return _MODELS[name](sc, int(n_ues), rng, speeds_mps=speeds_mps, speed_range=speed_range)
