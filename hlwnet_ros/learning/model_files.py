"""The ``.npz`` model-file format shared by every learned model (ATCNN, MSNN).

A model file is an uncompressed ``.npz`` holding the model's named float arrays plus one
``__meta__`` entry: a JSON object with at least ``format`` (:data:`FORMAT_VERSION`), ``kind``
(e.g. ``'atcnn'``) and ``scenario_hash`` (:meth:`Scenario.physics_hash` of the scenario the
model was trained on). Pickles are never loaded. Every failure raises
:class:`~hlwnet_ros.errors.ModelFileError` naming the file.
"""

import json
import os
import subprocess
import zipfile
from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ModelFileError

#: Version of the on-disk layout; bumped on incompatible changes.
FORMAT_VERSION = 1
META_KEY = '__meta__'
#: Folder of the models shipped with the package.
MODELS_DIR = Path(__file__).resolve().parent.parent / 'models'


def shipped_model_path(kind: str, scenario_name: str = 'ji2024') -> Path:
    """Path of the shipped model of ``kind`` for a scenario preset, e.g. ``atcnn_ji2024.npz``."""
    return MODELS_DIR / f'{kind}_{scenario_name}.npz'


def save_model(path, arrays: dict, meta: dict) -> Path:
    """Write ``arrays`` and ``meta`` to ``path`` atomically (temporary file, then rename).

    Args:
        path: destination ``.npz`` file; parent folders are created.
        arrays: name -> numpy array (numeric dtypes only).
        meta: JSON-serialisable metadata; must contain ``kind`` and ``scenario_hash``.

    Returns:
        The path written.
    """
    path = Path(path)
    for key in ('kind', 'scenario_hash'):
        if key not in meta:
            raise ValueError(f'model metadata needs {key!r}')
    if META_KEY in arrays:
        raise ValueError(f'array name {META_KEY!r} is reserved')
    full_meta = {'format': FORMAT_VERSION, **meta}
    payload = {name: np.asarray(value) for name, value in arrays.items()}
    payload[META_KEY] = np.frombuffer(json.dumps(full_meta, sort_keys=True).encode(), np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'wb') as fh:
        np.savez(fh, **payload)
    os.replace(tmp, path)
    return path


def load_model(path, kind: str, scenario=None) -> tuple:
    """Read a model file and check its kind and, if ``scenario`` is given, its scenario hash.

    Args:
        path: the ``.npz`` file.
        kind: the expected model kind (``'atcnn'``, ``'msnn'``, ...).
        scenario: a :class:`~hlwnet_ros.scenario.Scenario` whose ``physics_hash()`` must
            equal the file's ``scenario_hash``; ``None`` skips the check.

    Returns:
        ``(arrays, meta)``: dict of numpy arrays and the metadata dict.

    Raises:
        ModelFileError: the file is missing, unreadable, not a model file, of another kind,
            of an unknown format version, or trained for another scenario.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f'model file {path} not found')
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        meta = json.loads(arrays.pop(META_KEY).tobytes().decode())
    except KeyError:
        raise ModelFileError(f'model file {path} has no {META_KEY} entry: not an hlwnet '
                             f'model file') from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        raise ModelFileError(f'model file {path} is corrupt or not an .npz model file: '
                             f'{exc}') from None
    if not isinstance(meta, dict) or meta.get('format') != FORMAT_VERSION:
        raise ModelFileError(f'model file {path} has format {meta.get("format")!r}; this '
                             f'version reads format {FORMAT_VERSION}')
    if meta.get('kind') != kind:
        raise ModelFileError(f'model file {path} holds a {meta.get("kind")!r} model, '
                             f'expected {kind!r}')
    if scenario is not None and meta.get('scenario_hash') != scenario.physics_hash():
        raise ModelFileError(
            f'model file {path} was trained for scenario hash {meta.get("scenario_hash")} '
            f'({meta.get("scenario_name", "?")}), but scenario {scenario.name!r} has hash '
            f'{scenario.physics_hash()}: retrain the model for this scenario')
    return arrays, meta


def require_arrays(arrays: dict, names, path) -> None:
    """Raise :class:`ModelFileError` naming ``path`` if any of ``names`` is missing."""
    missing = [name for name in names if name not in arrays]
    if missing:
        raise ModelFileError(f'model file {path} lacks arrays {", ".join(missing)}')


def git_commit(repo_dir=None) -> str:
    """Short git commit of the source tree (``'unknown'`` outside a git checkout)."""
    repo_dir = repo_dir or Path(__file__).resolve().parent.parent.parent
    try:
        out = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=repo_dir,
                             capture_output=True, text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    return out.stdout.strip() or 'unknown'
