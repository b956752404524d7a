"""Where the files of a bag live: ``bags/NAME/metadata.yaml`` and ``bags/NAME/NAME_0.mcap``.

The MCAP file is named as ``ros2 bag record`` names it (``<bag>_<split index>.mcap``; we
never split). Commands accept the bag folder or the ``.mcap`` file itself.
"""

from pathlib import Path

import yaml

from hlwnet_ros.bags.metadata import METADATA_FILE, TOP_KEY
from hlwnet_ros.errors import BagError, ConfigError

SUMMARY_FILE = 'summary.json'
"""The run's metrics, written beside the bag by the recorder."""


def mcap_name(folder) -> str:
    """``NAME_0.mcap`` for the bag folder ``.../NAME``."""
    return f'{Path(folder).name}_0.mcap'


def bag_files(folder):
    """The files that make ``folder`` a bag: ``metadata.yaml`` and every ``.mcap`` file."""
    folder = Path(folder)
    return [p for p in [folder / METADATA_FILE, *sorted(folder.glob('*.mcap*'))]
            if p.exists()]


def prepare_folder(path, overwrite=False) -> Path:
    """Create the bag folder ``path``.

    The folder may exist and hold other files of the run (``hlwnet run`` puts
    ``params.yaml``, ``logs/`` and ``summary.json`` beside the bag), but no bag yet.

    Raises:
        ConfigError: ``path`` is a file, or holds a bag and ``overwrite`` is false.
    """
    folder = Path(path)
    if folder.suffix == '.mcap':
        raise ConfigError(f'bag path {folder} must be a folder (bags/NAME), not an .mcap file')
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f'bag path {folder} exists and is not a folder')
    old = bag_files(folder) if folder.exists() else []
    if old and not overwrite:
        raise ConfigError(f'bag folder {folder} already holds a bag ({old[0].name}); choose '
                          'another name or pass overwrite=True')
    for stale in old:
        stale.unlink()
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
