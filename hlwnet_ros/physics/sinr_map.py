"""The SINR map: the model evaluated once on a grid of cell centres, with a disk cache.

This is how the authors ran every simulation (MODEL.md §2.3): a UE's SINR is that of the
nearest cell centre, clipped to ``[sinr_min_db, sinr_max_db]``. The map depends only on the
scenario's physics fields, so it is cached on disk under
``$HLWNET_CACHE_DIR`` (default ``~/.cache/hlwnet_ros``) as ``sinr_map_<physics_hash>.npz``,
written atomically; an unreadable or mismatching cache file is rebuilt, never fatal.
"""

import logging
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from hlwnet_ros.physics.geometry import grid_centres, nearest_cells
from hlwnet_ros.physics.sinr_model import SinrModel
from hlwnet_ros.scenario import Scenario

LOG = logging.getLogger(__name__)

#: Environment variable naming the cache folder.
CACHE_ENV = 'HLWNET_CACHE_DIR'

#: Version of the cache file layout; bump it when the stored arrays change meaning.
CACHE_FORMAT = 1

#: Permissions of a written cache file (rw-r--r--).
CACHE_FILE_MODE = 0o644

#: Maps already loaded or built in this process, by physics hash.
_MEMORY = {}


@dataclass(frozen=True)
class SinrMap:
    """Clipped SINR of every AP at the centre of every map cell."""

    sinr_db: np.ndarray
    """(nx, ny, A) clipped SINR, dB; axis 0 is x, axis 1 is y, APs in paper order."""
    resolution: float
    """Cell side, metres."""
    x_centres: np.ndarray
    """(nx,) cell-centre x coordinates, metres."""
    y_centres: np.ndarray
    """(ny,) cell-centre y coordinates, metres."""
    room_size_m: tuple
    """(length, width) of the room, metres; lookups clamp positions into it."""
    physics_hash: str
    """``Scenario.physics_hash()`` of the scenario the map was built for."""

    @property
    def shape(self) -> tuple:
        """``(nx, ny, A)``."""
        return self.sinr_db.shape

    def cell_index(self, xy):
        """Nearest cell ``(ix (N,), iy (N,))`` of (N, 2) positions, clamped into the room."""
        return nearest_cells(xy, self.room_size_m, self.resolution, self.sinr_db.shape[:2])

    def lookup(self, xy) -> np.ndarray:
        """(N, A) clipped SINR, dB, of the nearest cell of each (N, 2) position."""
        ix, iy = self.cell_index(xy)
        return self.sinr_db[ix, iy]

    def save(self, path: str) -> None:
        """Write the map to ``path`` (.npz) atomically: a temporary file, then a rename."""
        folder = os.path.dirname(os.path.abspath(path))
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix='.sinr_map_', suffix='.tmp')
        try:
            with os.fdopen(fd, 'wb') as fh:
                np.savez(fh, sinr_db=self.sinr_db, resolution=self.resolution,
                         x=self.x_centres, y=self.y_centres,
                         room_size_m=np.asarray(self.room_size_m, dtype=float),
                         physics_hash=np.asarray(self.physics_hash),
                         cache_format=CACHE_FORMAT)
            os.chmod(tmp, CACHE_FILE_MODE)  # mkstemp makes it owner-only
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path: str) -> 'SinrMap':
        """Read a map written by :meth:`save` (raises OSError/ValueError/KeyError if bad)."""
        with np.load(path, allow_pickle=False) as data:
            if int(data['cache_format']) != CACHE_FORMAT:
                raise ValueError(f'{path}: cache format {int(data["cache_format"])}')
            return _frozen(cls(sinr_db=data['sinr_db'], resolution=float(data['resolution']),
                               x_centres=data['x'], y_centres=data['y'],
                               room_size_m=tuple(float(v) for v in data['room_size_m']),
                               physics_hash=str(data['physics_hash'])))


def _frozen(sinr_map: SinrMap) -> SinrMap:
    """Mark the arrays of a map read-only: it is shared by every user in the process."""
    for arr in (sinr_map.sinr_db, sinr_map.x_centres, sinr_map.y_centres):
        arr.flags.writeable = False
    return sinr_map


def build(sc: Scenario) -> SinrMap:
    """Evaluate the model at every cell centre of ``sc.channel_resolution_m`` (no cache)."""
    xs, ys = grid_centres(sc)
    gx, gy = np.meshgrid(xs, ys, indexing='ij')
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    sinr = SinrModel(sc).clipped_sinr_db(xy).reshape(len(xs), len(ys), sc.n_aps)
    return _frozen(SinrMap(sinr_db=sinr, resolution=float(sc.channel_resolution_m),
                           x_centres=xs, y_centres=ys,
                           room_size_m=(float(sc.room_length_m), float(sc.room_width_m)),
                           physics_hash=sc.physics_hash()))


def default_cache_dir() -> str:
    """``$HLWNET_CACHE_DIR`` if set, else ``~/.cache/hlwnet_ros``."""
    return os.environ.get(CACHE_ENV) or os.path.join(os.path.expanduser('~'), '.cache',
                                                     'hlwnet_ros')


def cache_path(sc: Scenario, cache_dir: str = None) -> str:
    """Path of the cache file of ``sc``'s map."""
    folder = cache_dir or default_cache_dir()
    return os.path.join(folder, f'sinr_map_{sc.physics_hash()}.npz')


def _matches(sinr_map: SinrMap, sc: Scenario) -> bool:
    """True when a loaded map is the map of ``sc`` (hash, shape, finite values)."""
    xs, ys = grid_centres(sc)
    return (sinr_map.physics_hash == sc.physics_hash()
            and sinr_map.sinr_db.shape == (len(xs), len(ys), sc.n_aps)
            and bool(np.isfinite(sinr_map.sinr_db).all()))


def _read_cache(path: str, sc: Scenario):
    """The cached map at ``path``, or None when it is missing, unreadable or stale."""
    if not os.path.exists(path):
        return None
    try:
        cached = SinrMap.load(path)
    except Exception as exc:  # any damage to a cache file means: rebuild it
        LOG.warning('rebuilding the SINR map: cache file %s is unreadable (%s)', path, exc)
        return None
    if not _matches(cached, sc):
        LOG.warning('rebuilding the SINR map: cache file %s does not match', path)
        return None
    return cached


def load_or_build(sc: Scenario, cache_dir: str = None) -> SinrMap:
    """The map of ``sc``: from this process, else from the disk cache, else built and saved.

    Args:
        sc: the scenario; its ``physics_hash()`` is the cache key.
        cache_dir: cache folder; default ``$HLWNET_CACHE_DIR`` or ``~/.cache/hlwnet_ros``.
            A folder that cannot be written only costs the rebuild next time.
    """
    key = sc.physics_hash()
    if key in _MEMORY:
        return _MEMORY[key]
    path = cache_path(sc, cache_dir)
    sinr_map = _read_cache(path, sc)
    if sinr_map is None:
        sinr_map = build(sc)
        try:
            sinr_map.save(path)
        except OSError as exc:
            LOG.warning('could not cache the SINR map at %s (%s)', path, exc)
    _MEMORY[key] = sinr_map
    return sinr_map


def clear_memory_cache() -> None:
    """Forget the maps held in this process (the disk cache stays)."""
    _MEMORY.clear()
