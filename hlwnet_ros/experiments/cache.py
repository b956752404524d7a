"""The trial cache: every finished trial on disk, so an interrupted sweep resumes.

One trial is one ``(RunConfig, seed)``. Its key is the SHA-256 of the configuration (every
field except ``seed`` and ``trials``, the scenario in full), the seed and the *code
version*: a digest of the package source that can change a trial's numbers (everything but
the CLI, benchmarks, experiments, ROS layers and the offline training, labelling and
plotting modules) and, for policies that load learned
models, of the model files they may read. A retrained model or an edited engine therefore
misses the cache instead of returning stale numbers.

Each entry is one small JSON file ``<dir>/<key[:2]>/<key>.json``, written atomically
(temporary file, then rename): a run killed mid-write leaves no torn entry. The folder is
``--cache-dir`` if given, else ``$HLWNET_CACHE_DIR/trials``, else ``<out>/.cache/trials``.
"""

import functools
import hashlib
import json
import os
from pathlib import Path
from typing import Optional

import hlwnet_ros

#: Environment variable of the shared cache root (also the SINR-map cache).
CACHE_ENV = 'HLWNET_CACHE_DIR'
#: Bumped when the stored record changes meaning.
RECORD_VERSION = 1
#: Policies that load no model file (their trials do not depend on the models folder).
MODEL_FREE_POLICIES = frozenset({'sss', 'sss-ttt', 'gt'})
#: Package folders whose code cannot change a trial's numbers.
_NOT_TRIAL_CODE = frozenset({'experiments', 'cli', 'bench', 'middleware', 'nodes', 'graph',
                             'bags', '__pycache__'})
#: Modules that only train, label or plot (never run inside a trial).
_OFFLINE_PATTERNS = ('train_*.py', '*_torch.py', '*_dataset.py', '*_evaluation.py',
                     'map_plot.py')
_PACKAGE_DIR = Path(hlwnet_ros.__file__).resolve().parent


def default_cache_dir(out_dir) -> Path:
    """``$HLWNET_CACHE_DIR/trials`` if the variable is set, else ``<out_dir>/.cache/trials``."""
    root = os.environ.get(CACHE_ENV)
    if root:
        return Path(root) / 'trials'
    return Path(out_dir) / '.cache' / 'trials'


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 over the package's trial-relevant ``.py`` files (path and content)."""
    sha = hashlib.sha256(hlwnet_ros.__version__.encode())
    for path in sorted(_PACKAGE_DIR.rglob('*.py')):
        rel = path.relative_to(_PACKAGE_DIR)
        if rel.parts[0] in _NOT_TRIAL_CODE or any(path.match(p) for p in _OFFLINE_PATTERNS):
            continue
        sha.update(str(rel).encode())
        sha.update(path.read_bytes())
    return sha.hexdigest()


def _file_digest(path: Path) -> str:
    stat = path.stat()
    return _cached_file_digest(str(path), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=256)
def _cached_file_digest(path: str, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def model_files(policy: str, policy_options: dict, scenario_name: str) -> list:
    """The shipped model files ``policy`` loads by default (globs; every file if unknown)."""
    atcnn = f'atcnn_{scenario_name}.npz'
    from hlwnet_ros.learning.msnn_labels import DEFAULT_CRITERION
    criterion = policy_options.get('msnn_criterion', DEFAULT_CRITERION)
    return {'atcnn': [atcnn], 'atcnn-lr': [atcnn],
            'ms-atcnn': [atcnn, f'msnn_{criterion}_type[1-4].npz'],
            'rnn-atcnn': [atcnn, f'rnn_{scenario_name}.npz']}.get(policy, ['*.npz'])


def models_digest(policy: str, policy_options: dict, scenario_name: str = 'ji2024') -> str:
    """Digest of the model files a policy may load ('' for model-free policies).

    Covers the shipped files it loads by default (:func:`model_files`) and every ``.npz``
    of a folder or file named in the policy options (``atcnn_model``, ``msnn_models``,
    ``rnn_model``, ...), so retraining one model invalidates only the trials that use it.
    """
    if policy in MODEL_FREE_POLICIES:
        return ''
    from hlwnet_ros.learning.model_files import MODELS_DIR
    files = [p for pattern in model_files(policy, policy_options, scenario_name)
             for p in sorted(Path(MODELS_DIR).glob(pattern))]
    for value in policy_options.values():
        if isinstance(value, str) and (os.sep in value or value.endswith('.npz')):
            place = Path(value)
            files += sorted(place.glob('*.npz')) if place.is_dir() else [place]
    sha = hashlib.sha256()
    for path in files:
        if path.is_file():
            sha.update(f'{path}:{_file_digest(path)};'.encode())
    return sha.hexdigest()


def trial_key(cfg, seed: int) -> str:
    """Cache key of trial ``seed`` of the run configuration ``cfg``."""
    config = cfg.to_dict()
    for name in ('seed', 'trials'):
        config.pop(name, None)
    payload = {'config': config, 'seed': int(seed), 'record': RECORD_VERSION,
               'code': source_digest(),
               'models': models_digest(cfg.policy, dict(cfg.policy_options), cfg.scenario.name)}
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


class TrialCache:
    """Finished trial records on disk (see the module docstring).

    Args:
        root: the cache folder (created on first write).
    """

    def __init__(self, root):
        self.root = Path(root)
        self.hits = 0
        """Lookups answered from disk."""
        self.writes = 0
        """Records written."""

    def _path(self, key: str) -> Path:
        return self.root / key[:2] / f'{key}.json'

    def get(self, key: str) -> Optional[dict]:
        """The record stored under ``key``, or None (a torn or foreign file counts as none)."""
        path = self._path(key)
        try:
            record = json.loads(path.read_text(encoding='utf-8'))
        except (OSError, ValueError):
            return None
        if not isinstance(record, dict) or record.get('_key') != key:
            return None
        self.hits += 1
        return record

    def put(self, key: str, record: dict) -> None:
        """Store ``record`` under ``key`` atomically; a cache that cannot be written is skipped."""
        path = self._path(key)
        tmp = path.with_name(f'{path.name}.{os.getpid()}.tmp')
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps(dict(record, _key=key), sort_keys=True), encoding='utf-8')
            os.replace(tmp, path)
            self.writes += 1
        except OSError:
            tmp.unlink(missing_ok=True)
