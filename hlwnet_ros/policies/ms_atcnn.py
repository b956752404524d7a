"""MS-ATCNN (paper Alg. 1): per UE, ATCNN picks the host and an MSNN the next update interval.

At each of its own update instants t0 a UE k

1. runs ATCNN on the network as it knows it (``x_O``: every UE's SINR and rate, with
   ``--condition-info oracle`` the others' true current state, with ``last-reported`` each
   one's state as of its own last update; the engine builds that
   :class:`~hlwnet_ros.policies.base.Observation`) and gets its host y_k;
2. hands over if y_k differs from its previous host (the engine applies the host);
3. runs the MSNN of y_k's AP type (I..IV) on z_k = [SINR to y_k, theta, speed] at t0
   (:mod:`~hlwnet_ros.learning.msnn_features`), giving T_k;
4. is due again at t0 + T_k (``Decision.next_interval_s``).

The MSNN input and type are those of the host ATCNN has just chosen, as in Alg. 1 and as in
the labels (AP type = ATCNN's host at t0). The authors' loop refreshed every interval with
the state of the *last* UE (a stale loop variable ``i`` for ``j``, MODEL.md §8.3); here each
UE's interval comes from its own state (bug fixed), and ATCNN runs only for the UEs that are
due, not for all of them at every single update.

Both networks run without numba, exactly as the node graph's UE agents and APs run them:
ATCNN as :class:`~hlwnet_ros.learning.atcnn_numpy.NumpyAtcnn` (one numpy pass per due UE,
on one BLAS thread) and the MSNN in plain floats (:meth:`MsnnSet.interval_s`). Most steps
have one or two due UEs, and a process's first numba call costs about 0.5 s, more than all
the decisions of a 10 s, 50-UE run together (MODEL.md §8.4 speeds; ``hlwnet bench engine``).

Options (``PolicyContext.options``): ``msnn_criterion`` = ``ji2024`` (default,
:data:`~hlwnet_ros.learning.msnn_labels.DEFAULT_CRITERION`) | ``paper`` (which shipped
MSNNs), ``msnn_models`` (folder of ``msnn_*.npz``, default the shipped one), ``atcnn_model``
(ATCNN file, default the shipped one of the scenario).
"""

import math
from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning.atcnn_numpy import NumpyAtcnn
from hlwnet_ros.learning.blas_threads import OneBlasThread
from hlwnet_ros.learning.msnn_features import movement_angle_one
from hlwnet_ros.learning.model_files import MODELS_DIR, shipped_model_path
from hlwnet_ros.learning.msnn_inference import AP_TYPES, MsnnSet, model_name
from hlwnet_ros.learning.msnn_labels import CRITERIA, DEFAULT_CRITERION
from hlwnet_ros.physics.geometry import ap_positions, ap_types
from hlwnet_ros.policies.base import Decision, Observation, Policy, PolicyContext

#: The authors' runtimes used as decision delays (mytopo): ATCNN 2 ms, MSNN 164 us, seconds.
JI2024_ATCNN_RUNTIME_S = 0.002
JI2024_MSNN_RUNTIME_S = 0.000164


class MsAtcnnPolicy(Policy):
    """User-centric MS-ATCNN: ATCNN host decisions with MSNN update intervals per UE."""

    name = 'ms-atcnn'
    summary = ('MS-ATCNN (paper Alg. 1): per UE, ATCNN picks the host and the MSNN of its '
               'AP type the next update interval')
    schedule = 'user'

    def __init__(self, ctx: PolicyContext, atcnn=None, msnn: MsnnSet = None):
        """Load ATCNN and the four MSNNs of the chosen criterion (errors name the file).

        Args:
            ctx: the policy context (options in the module docstring).
            atcnn: an object with ``decide_one(sinr_db, rates_mbps, target)`` like
                :class:`NumpyAtcnn`, instead of loading one (tests, nodes).
            msnn: an :class:`MsnnSet` instead of loading the criterion's files.
        """
        super().__init__(ctx)
        criterion = ctx.options.get('msnn_criterion', DEFAULT_CRITERION)
        if criterion not in CRITERIA:
            raise ConfigError(f'--msnn-criterion must be one of {" | ".join(CRITERIA)}; '
                              f'got {criterion!r}')
        self.criterion = criterion
        self.atcnn = atcnn if atcnn is not None else _load_atcnn(
            ctx.options.get('atcnn_model'), self.scenario)
        self.msnn = msnn if msnn is not None else _load_msnn(
            criterion, ctx.options.get('msnn_models'), self.scenario)
        self.ap_xy = ap_positions(self.scenario)[:, :2]
        self.ap_types = ap_types(self.scenario)
        self.hosts = np.full(ctx.n_ues, -1, dtype=np.int64)
        """(N,) each UE's host as of its last decision (-1 before its first)."""
        self._one_blas_thread = OneBlasThread()

    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """ATCNN host and MSNN interval for each due UE (Alg. 1, one pass per UE)."""
        ues = np.asarray(ues, dtype=np.int64)
        hosts = np.empty(len(ues), dtype=np.int64)
        intervals = np.empty(len(ues))
        with self._one_blas_thread:
            for i, k in enumerate(ues.tolist()):
                hosts[i], intervals[i] = self._decide_one(obs, k)
        previous = self.hosts[ues]
        handovers = int(np.count_nonzero((previous >= 0) & (previous != hosts)))
        self.hosts[ues] = hosts
        return Decision(hosts=hosts, next_interval_s=intervals,
                        info={'handovers': handovers, 'msnn_criterion': self.criterion})

    def _decide_one(self, obs: Observation, k: int) -> tuple:
        """``(host, interval s)`` of UE ``k``: ATCNN, then the MSNN of the new host's type."""
        host = int(self.atcnn.decide_one(obs.sinr_db, obs.rates_mbps, k))
        x, y = obs.positions[k].tolist()
        vx, vy = obs.velocities[k].tolist()
        ap_x, ap_y = self.ap_xy[host].tolist()
        theta = movement_angle_one(x, y, vx, vy, ap_x, ap_y)
        interval = self.msnn.interval_s(int(self.ap_types[host]), float(obs.sinr_db[k, host]),
                                        theta, math.hypot(vx, vy))
        return host, interval

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' ATCNN + MSNN runtime per update (2 ms + 164 us), seconds."""
        return JI2024_ATCNN_RUNTIME_S + JI2024_MSNN_RUNTIME_S


#: Loaded models by (file stamps, scenario hash): every trial builds a policy, and reading
#: the .npz files again would cost more than a whole short run.
_MODEL_CACHE = {}


def _cached(paths, scenario, loader):
    stamps = []
    for path in map(Path, paths):
        stat = path.stat() if path.is_file() else None
        stamps.append((str(path), stat and stat.st_mtime_ns, stat and stat.st_size))
    key = (tuple(stamps), scenario.physics_hash())
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = loader()  # raises (naming the file) before anything is cached
    return _MODEL_CACHE[key]


def _load_atcnn(path, scenario):
    path = path if path is not None else shipped_model_path('atcnn', scenario.name)
    return _cached([path], scenario, lambda: NumpyAtcnn.load(path, scenario))


def _load_msnn(criterion, folder, scenario):
    folder = Path(folder) if folder is not None else MODELS_DIR
    paths = [folder / f'{model_name(criterion, t)}.npz' for t in AP_TYPES]
    return _cached(paths, scenario, lambda: MsnnSet.load(criterion, folder, scenario))
