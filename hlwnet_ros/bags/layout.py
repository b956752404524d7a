"""Where the files of a bag live: ``bags/NAME/metadata.yaml`` and ``bags/NAME/NAME_0.mcap``.

The MCAP file is named as ``ros2 bag record`` names it (``<bag>_<split index>.mcap``; we
never split). Commands accept the bag folder or the ``.mcap`` file itself.
"""

from pathlib import Path

import yaml

from hlwnet_ros.bags.metadata import METADATA_FILE, TOP_KEY, load_yaml
from hlwnet_ros.errors import BagError, ConfigError, CorruptBagError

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


def resolve(path, trust_metadata=True):
    """``(bag folder, MCAP file)`` of a bag given as its folder or its ``.mcap`` file.

    The file is the one ``metadata.yaml`` lists, else the folder's first ``.mcap`` file.
    A listed path that leads out of the folder (``../other/x.mcap``, an absolute path, a
    link) is never followed.

    Args:
        path: the bag folder or its ``.mcap`` file.
        trust_metadata: refuse a folder whose ``metadata.yaml`` lists such a path (the
            readers); ``False`` ignores the listing (``bag recover``, which rebuilds it).

    Raises:
        CorruptBagError: ``metadata.yaml`` lists a path outside the folder (exit 1).
        BagError: nothing bag-like at ``path``.
    """
    path = Path(path)
    if path.is_file() and path.suffix == '.mcap':
        return path.parent, path
    if not path.is_dir():
        raise BagError(f'no bag at {path}: expected a folder with metadata.yaml and an '
                       '.mcap file, or an .mcap file')
    listed = _listed_file(path)
    if listed is not None:
        inside = _inside(path, listed)
        if inside is None and trust_metadata:
            raise CorruptBagError(f'{path / METADATA_FILE} lists {listed}, outside the bag '
                                  f'folder; refusing it (`hlwnet bag recover {path}` '
                                  'rebuilds the metadata)')
        if inside is not None and inside.is_file():
            return path, inside
    found = sorted(p for p in path.glob('*.mcap') if p.is_file() and not p.is_symlink())
    if not found:
        raise BagError(f'no .mcap file in {path}')
    return path, found[0]


def _inside(folder, relative):
    """``folder / relative`` when it stays inside ``folder`` (links resolved), else None."""
    if Path(relative).is_absolute():
        return None
    candidate = folder / relative
    if candidate.resolve().parent != folder.resolve():
        return None
    return candidate


def _listed_file(folder):
    """The first of ``relative_file_paths`` in ``metadata.yaml`` (a str), or None."""
    meta = folder / METADATA_FILE
    if not meta.is_file():
        return None
    try:
        info = load_yaml(meta.read_text(encoding='utf-8'))[TOP_KEY]
        listed = info['relative_file_paths'][0]
    except (yaml.YAMLError, UnicodeDecodeError, TypeError, KeyError, IndexError):
        return None
    return listed if isinstance(listed, str) and listed else None


def summary_path(folder):
    """``summary.json`` in the bag folder, or ``None``."""
    candidate = Path(folder) / SUMMARY_FILE
    return candidate if candidate.is_file() else None
