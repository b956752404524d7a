"""Where the package's data lives: message schemas, model weights and launch files.

Every finder looks in the same order: the source tree (a checkout or an editable install),
then the copy bundled inside the installed Python package (``pip install .``), then the
``share/hlwnet_ros`` folder of each install prefix (``colcon build``, ``setup.py install``,
``AMENT_PREFIX_PATH``). The first folder that actually holds such files wins.
"""

import os
import sys
from pathlib import Path

from hlwnet_ros.errors import HlwnetError, ModelFileError

PACKAGE_NAME = 'hlwnet_ros'
PACKAGE_DIR = Path(__file__).resolve().parent
"""The ``hlwnet_ros`` Python package folder."""

LAUNCH_GLOB = '*launch.[pxy][yma]*'
"""Launch files: ``*.launch.py``, ``*.launch.xml``, ``*.launch.yaml`` (the ROS convention)."""


def source_root():
    """The repository root when running from a checkout, else ``None``."""
    root = PACKAGE_DIR.parent
    if (root / 'setup.py').is_file() and (root / 'package.xml').is_file():
        return root
    return None


def share_dirs():
    """``share/hlwnet_ros`` of every prefix this install may live under, most likely first."""
    prefixes = []
    # .../PREFIX/lib/pythonX.Y/site-packages/hlwnet_ros
    if len(PACKAGE_DIR.parents) > 3:
        prefixes.append(PACKAGE_DIR.parents[3])
    prefixes.append(Path(sys.prefix))
    for entry in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if entry:
            prefixes.append(Path(entry))
    unique = list(dict.fromkeys(prefixes))
    return [prefix / 'share' / PACKAGE_NAME for prefix in unique]


def _has_msg_schemas(folder):
    return any(folder.glob('msg/*.msg')) or any(folder.glob('srv/*.srv'))


def _has_models(folder):
    return any(folder.glob('*.npz'))


def _has_launch_files(folder):
    return any(folder.glob(LAUNCH_GLOB))


def _first(candidates, holds, what, error):
    for folder in candidates:
        if folder.is_dir() and holds(folder):
            return folder
    looked = ', '.join(str(c) for c in candidates)
    raise error(f'no {what} found; looked in: {looked}')


def _candidates(source_sub, bundled_sub, share_sub):
    root = source_root()
    found = [root / source_sub] if root is not None else []
    if bundled_sub is not None:
        found.append(PACKAGE_DIR / bundled_sub)
    found += [share / share_sub for share in share_dirs()]
    return list(dict.fromkeys(found))


def msg_schema_dir() -> Path:
    """Folder of the ``hlwnet_msgs`` interface package (``msg/*.msg``, ``srv/*.srv``).

    Raises:
        HlwnetError: no folder with message schemas exists (a broken install).
    """
    return _first(_candidates('msg_schemas', '_msg_schemas', 'msg_schemas'),
                  _has_msg_schemas, 'message schemas (msg/*.msg, srv/*.srv)', HlwnetError)


def models_dir() -> Path:
    """Folder of the shipped model weights (``*.npz``).

    Raises:
        ModelFileError: no folder holds any ``.npz`` weights.
    """
    return _first(_candidates(os.path.join(PACKAGE_NAME, 'models'), 'models', 'models'),
                  _has_models, 'model weights (*.npz)', ModelFileError)


def launch_dir() -> Path:
    """Folder of the ROS 2 launch files (``*.launch.py``).

    Raises:
        HlwnetError: no folder holds any launch file.
    """
    return _first(_candidates('launch', '_launch', 'launch'),
                  _has_launch_files, 'launch files (*.launch.py)', HlwnetError)
