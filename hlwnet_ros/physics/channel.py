"""One channel API for the engine and the node graph: map lookup or exact evaluation.

``make_channel(sc)`` follows ``sc.channel_mode``:

* ``map`` (default, the authors' method): nearest-cell lookup in the cached
  :class:`~hlwnet_ros.physics.sinr_map.SinrMap`;
* ``exact``: the physical model at the UE positions, vectorised over UEs. The WiFi fading is
  the map cell's frozen draw, so exact and map agree at the cell centres.

Either way :meth:`Channel.sinr_db` returns (N, A) SINR in dB clipped to
``[sinr_min_db, sinr_max_db]``, positions clamped into the room.
"""

from typing import Optional

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.physics import sinr_map as sinr_map_module
from hlwnet_ros.physics.capacity import capacity_mbps
from hlwnet_ros.physics.sinr_model import SinrModel
from hlwnet_ros.scenario import Scenario

#: Channel evaluation modes (``Scenario.channel_mode``).
MODES = ('map', 'exact')


class Channel:
    """SINR and capacity of every AP at any set of UE positions."""

    def __init__(self, sc: Scenario, mode: str, sinr_map=None, model: SinrModel = None):
        """Wrap a built map (``mode='map'``) or a model (``mode='exact'``)."""
        if mode not in MODES:
            raise ConfigError(f'channel_mode must be one of {", ".join(MODES)}; got {mode!r}')
        if (mode == 'map') != (sinr_map is not None) or (mode == 'exact') != (model is not None):
            raise ValueError('map mode needs sinr_map, exact mode needs model')
        self.scenario = sc
        self.mode = mode
        self.map: Optional[sinr_map_module.SinrMap] = sinr_map
        self.model: Optional[SinrModel] = model
        # capacity is a function of the cell's SINR only: look it up too, as the engine
        # asks for both at every step
        self._capacity_map = None if sinr_map is None else capacity_mbps(sinr_map.sinr_db, sc)

    @property
    def n_aps(self) -> int:
        """Number of APs (columns of :meth:`sinr_db`)."""
        return self.scenario.n_aps

    def sinr_db(self, xy) -> np.ndarray:
        """(N, A) clipped SINR in dB at (N, 2) positions, metres."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        if self.mode == 'map':
            return self.map.lookup(xy)
        return self.model.clipped_sinr_db(xy)

    def capacity_mbps(self, xy) -> np.ndarray:
        """(N, A) link capacity in Mbps at (N, 2) positions."""
        return self.sinr_and_capacity(xy)[1]

    def sinr_and_capacity(self, xy) -> tuple:
        """``(sinr_db, capacity_mbps)``, both (N, A), at (N, 2) positions (one lookup)."""
        if self.mode == 'map':
            ix, iy = self.map.cell_index(xy)
            return self.map.sinr_db[ix, iy], self._capacity_map[ix, iy]
        sinr = self.sinr_db(xy)
        return sinr, capacity_mbps(sinr, self.scenario)


def make_channel(sc: Scenario, cache_dir: str = None, mode: str = None) -> Channel:
    """Build the channel of ``sc``.

    Args:
        sc: the scenario.
        cache_dir: SINR-map cache folder (map mode); default ``$HLWNET_CACHE_DIR`` or
            ``~/.cache/hlwnet_ros``.
        mode: ``'map'`` or ``'exact'``; default ``sc.channel_mode``.

    Raises:
        ConfigError: an unknown mode.
    """
    mode = sc.channel_mode if mode is None else mode
    if mode == 'map':
        return Channel(sc, 'map', sinr_map=sinr_map_module.load_or_build(sc, cache_dir))
    if mode == 'exact':
        return Channel(sc, 'exact', model=SinrModel(sc))
    raise ConfigError(f'channel_mode must be one of {", ".join(MODES)}; got {mode!r}')
