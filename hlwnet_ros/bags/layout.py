"""Where the files of a bag live: ``bags/NAME/metadata.yaml`` and ``bags/NAME/NAME_0.mcap``.

The MCAP file is named as ``ros2 bag record`` names it (``<bag>_<split index>.mcap``; we
never split). Commands accept the bag folder or the ``.mcap`` file itself.
"""

import shutil
from pathlib import Path

import yaml

from hlwnet_ros.bags.metadata import METADATA_FILE, TOP_KEY
from hlwnet_ros.errors import BagError, ConfigError

SUMMARY_FILE = 'summary.json'
"""The run's metrics, written beside the bag by the recorder."""


def mcap_name(folder) -> str:
    """``NAME_0.mcap`` for the bag folder ``.../NAME``."""
    return f'{Path(folder).name}_0.mcap'


def prepare_folder(path, overwrite=False) -> Path:
    """Create an empty bag folder ``path`` (ConfigError if it holds a bag already)."""
    folder = Path(path)
    if folder.suffix == '.mcap':
        raise ConfigError(f'bag path {folder} must be a folder (bags/NAME), not an .mcap file')
    if folder.exists():
        if not folder.is_dir():
            raise ConfigError(f'bag path {folder} exists and is not a folder')
        if any(folder.iterdir()):
            if not overwrite:
                raise ConfigError(f'bag folder {folder} is not empty; choose another name or '
                                  'pass overwrite=True (--overwrite)')
            shutil.rmtree(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def resolve(path):
    """``(bag folder, MCAP file)`` of a bag given as its folder or its ``.mcap`` file.

    Raises:
        BagError: nothing bag-like at ``path``.
    """
    path = Path(path)
    if path.is_file() and path.suffix == '.mcap':
        return path.parent, path
    if not path.is_dir():
        raise BagError(f'no bag at {path}: expected a folder with metadata.yaml and an '
                       '.mcap file, or an .mcap file')
    listed = _listed_file(path)
    if listed is not None and listed.is_file():
        return path, listed
    found = sorted(path.glob('*.mcap'))
    if not found:
        raise BagError(f'no .mcap file in {path}')
    return path, found[0]


def _listed_file(folder):
    meta = folder / METADATA_FILE
    if not meta.is_file():
        return None
    try:
        info = yaml.safe_load(meta.read_text())[TOP_KEY]
        return folder / info['relative_file_paths'][0]
    except (yaml.YAMLError, TypeError, KeyError, IndexError):
        return None


def summary_path(folder):
    """``summary.json`` in the bag folder, or ``None``."""
    candidate = Path(folder) / SUMMARY_FILE
    return candidate if candidate.is_file() else None
