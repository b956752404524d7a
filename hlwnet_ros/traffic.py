"""UE data-rate requirements: Gamma-distributed, clipped (MODEL.md §4).

The authors draw ``clip(np.random.gamma(shape=1, scale=100, N), 10, 500)`` Mbps once per
run. With shape 1 (exponential, mean 100 Mbps) the clipped mean is
``10 + 100 (e^-0.1 - e^-5) ≈ 99.8`` Mbps.
"""

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.scenario import Scenario


def draw_rates(sc: Scenario, n: int, rng: np.random.Generator) -> np.ndarray:
    """Draw ``n`` UEs' data-rate requirements R_j, Mbps.

    ``clip(Gamma(shape=k, scale=mean/k), rate_min, rate_max)`` with k = ``sc.rate_shape``
    and mean ``sc.rate_mean_mbps`` (the mean before clipping).

    Args:
        sc: the scenario (``rate_*`` fields).
        n: number of UEs, >= 0.
        rng: the traffic generator.

    Returns:
        (n,) float rates, Mbps.

    Raises:
        ConfigError: ``n`` is not a non-negative integer.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ConfigError(f'number of UEs (--ues) must be an integer >= 0, got {n!r}')
    scale_mbps = sc.rate_mean_mbps / sc.rate_shape
    rates = rng.gamma(shape=sc.rate_shape, scale=scale_mbps, size=int(n))
    return np.clip(rates, sc.rate_min_mbps, sc.rate_max_mbps)
