"""Output folders and files: nothing already written is replaced unless the user says so.

Every command that writes results checks its destination *before* it writes anything:

- :func:`claim_run_folder` (``hlwnet run --out``, ``hlwnet check graph --out``, the folder
  of a salvaged bag): a missing or empty folder is taken; a non-empty one is refused
  (:class:`~hlwnet_ros.errors.ConfigError`, exit 2) unless ``overwrite``, which replaces the
  whole previous run, and only a folder that holds one (a ``params.yaml``, ``summary.json``
  or ``metadata.yaml``), so ``--overwrite`` never empties a home folder or a source tree.
- :func:`check_files_free` (``hlwnet plot --out``): the files about to be written must not
  exist unless ``overwrite``; other files in the folder are left alone.
"""

import os
import shutil
import tempfile
from pathlib import Path

from hlwnet_ros.errors import ConfigError

RUN_MARKERS = ('params.yaml', 'summary.json', 'metadata.yaml')
"""Files of which one marks a folder as a previous run that ``--overwrite`` may replace."""


def check_run_folder(path, *, flag='--out', overwrite=False) -> bool:
    """Check that ``path`` can become the run's output folder; nothing is written.

    Args:
        path: the output folder.
        flag: the option that named it, for the messages.
        overwrite: a previous run there may be replaced.

    Returns:
        Whether a previous run is there (it will be replaced by :func:`claim_run_folder`).

    Raises:
        ConfigError: ``path`` is a file, holds files without ``overwrite``, or holds files
            that are not a previous run.
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f'{flag} {path} exists and is not a folder')
    if not folder.exists():
        return False
    entries = sorted(p.name for p in folder.iterdir())
    if not entries:
        return False
    shown = ', '.join(entries[:4]) + (f' (+{len(entries) - 4} more)' if len(entries) > 4
                                      else '')
    if not overwrite:
        raise ConfigError(f'{flag} {path} is not empty ({shown}); choose a new folder, or pass '
                          '--overwrite to replace the previous run there')
    if not any((folder / name).is_file() for name in RUN_MARKERS):
        raise ConfigError(f'{flag} {path} holds files but no previous run (none of '
                          f'{", ".join(RUN_MARKERS)}): --overwrite replaces runs only; '
                          'choose a new folder')
    here = Path.cwd().resolve()
    if folder.resolve() in (here, *here.parents):
        raise ConfigError(f'{flag} {path} is the current folder or above it; choose a new '
                          'folder')
    return True


def claim_run_folder(path, *, flag='--out', overwrite=False, log=None) -> Path:
    """Check ``path`` (:func:`check_run_folder`), empty it if allowed, create it.

    Args:
        path: the output folder.
        flag: the option that named it, for the messages.
        overwrite: replace a previous run there (``log`` is told so).
        log: ``callable(text)`` told when a previous run is replaced.

    Returns:
        The folder, existing, empty and writable.

    Raises:
        ConfigError: :func:`check_run_folder` refused it, or it cannot be created or
            written (a read-only place, ``/proc``, a missing drive).
    """
    folder = Path(path)
    if check_run_folder(folder, flag=flag, overwrite=overwrite):
        if log is not None:
            log(f'{flag} {path}: replacing the previous run there (--overwrite)')
        for entry in folder.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        # a real write: root passes os.access() checks on folders it still cannot write
        fd, probe = tempfile.mkstemp(prefix='.hlwnet-write-check-', dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(f'{flag} {path}: cannot write there ({exc.strerror or exc})') from None
    return folder


def check_files_free(paths, *, flag='--out', overwrite=False) -> None:
    """Refuse to write ``paths`` where one exists already (unless ``overwrite``).

    Raises:
        ConfigError: a path's folder is a file, or a path exists (as a folder even with
            ``overwrite``).
    """
    paths = [Path(p) for p in paths]
    for parent in {p.parent for p in paths}:
        if parent.exists() and not parent.is_dir():
            raise ConfigError(f'{flag} {parent} exists and is not a folder')
    existing = [p for p in paths if p.exists() or p.is_symlink()]
    for p in existing:
        if p.is_dir():
            raise ConfigError(f'{flag}: {p} is a folder; it would be overwritten by a file')
    if existing and not overwrite:
        names = ', '.join(p.name for p in existing)
        raise ConfigError(f'{flag} {existing[0].parent} already holds {names}; choose a new '
                          'folder, or pass --overwrite to replace them')
