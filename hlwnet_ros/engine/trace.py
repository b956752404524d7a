"""The ``--trace`` file: per-step associations, throughputs and positions of every trial.

One compressed ``.npz``; arrays carry a leading trial axis K (in seed order):

* ``seeds`` (K,), ``time_s`` (T,) seconds, ``rates_mbps`` (K, N) Mbps,
* ``association`` (K, T, N) host AP in effect (0-based, WiFi = ``scenario.wifi_index``),
* ``throughput_mbps`` (K, T, N) per-UE throughput, Mbps,
* ``positions`` (K, T, N, 2) metres,
* ``config_json`` (a 0-d string): the run configuration as JSON.
"""

import json
from typing import List

import numpy as np

from hlwnet_ros.engine.metrics import TrialResult
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import ConfigError

TRACE_KEYS = ('association', 'throughput_mbps', 'positions', 'rates_mbps')


def write_trace(path: str, cfg: RunConfig, results: List[TrialResult]) -> None:
    """Write the traces of ``results`` (run with ``trace=True``) to ``path``."""
    if any(r.trace is None for r in results):
        raise ValueError('every trial must have been run with trace=True')
    arrays = {key: np.stack([r.trace[key] for r in results]) for key in TRACE_KEYS}
    arrays['seeds'] = np.array([r.seed for r in results], dtype=np.int64)
    arrays['time_s'] = results[0].trace['time_s']
    arrays['config_json'] = np.array(json.dumps(cfg.to_dict(), sort_keys=True))
    try:
        with open(path, 'wb') as fh:
            np.savez_compressed(fh, **arrays)
    except OSError as exc:
        raise ConfigError(f'--trace: cannot write {path}: {exc}') from None


def read_trace(path: str) -> dict:
    """Load a trace written by :func:`write_trace` into a dict of arrays."""
    with np.load(path, allow_pickle=False) as data:
        out = {key: data[key] for key in data.files}
    out['config'] = json.loads(str(out.pop('config_json')))
    return out
