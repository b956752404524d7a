"""Exceptions shared by the whole package.

Every error a user can cause (a bad config, a bad flag, a corrupt file) is a
:class:`HlwnetError`; the CLI prints its message and exits with its ``exit_code``.
"""


class HlwnetError(Exception):
    """Base class of every user-facing error; the CLI exits with ``exit_code``."""

    exit_code = 1


class ConfigError(HlwnetError, ValueError):
    """A malformed or out-of-range configuration value or command-line flag."""

    exit_code = 2


class ModelFileError(HlwnetError):
    """A missing, corrupt or mismatched model file."""

    exit_code = 2


class BagError(HlwnetError):
    """A missing, corrupt or unreadable recording."""

    exit_code = 2


class CorruptBagError(BagError):
    """A bag whose bytes were altered: a CRC of it does not match.

    A failed check rather than a usage error, so the CLI exits 1; ``hlwnet bag recover``
    salvages the intact chunks.
    """

    exit_code = 1
