"""Node loggers with ROS 2 console output and ``--log-level`` handling.

Lines look like rcutils' default console format,
``[INFO] [1700000000.123456789] [ap_3]: admitted ue 7``, and go to stderr. Levels are
``debug info warn error fatal`` (any case); ``--log-level LEVEL`` sets the default and
``--log-level NAME:=LEVEL`` one logger. ``throttle_duration_sec`` and ``once`` work as in
rclpy, so a node can log every dropped message without flooding the console.
"""

import sys
import time

from hlwnet_ros.errors import ConfigError

LEVELS = {'DEBUG': 10, 'INFO': 20, 'WARN': 30, 'ERROR': 40, 'FATAL': 50}
"""Level name -> severity (rcutils values)."""

DEFAULT_LEVEL = LEVELS['INFO']


def parse_level(text: str) -> int:
    """Severity of a level name (``debug``, ``INFO``, ``warning`` ...).

    Raises:
        ConfigError: an unknown level.
    """
    name = str(text).strip().upper()
    name = 'WARN' if name == 'WARNING' else name
    if name not in LEVELS:
        raise ConfigError(f'--log-level must be one of {", ".join(n.lower() for n in LEVELS)}; '
                          f'got {text!r}')
    return LEVELS[name]


class Logger:
    """A named logger; ``get_child`` gives ``name.child`` with the same level."""

    def __init__(self, name: str, level: int = DEFAULT_LEVEL, stream=None):
        self.name = name
        self.level = level
        self._stream = stream
        self._last = {}

    def get_child(self, name: str) -> 'Logger':
        """A logger called ``<this name>.<name>``."""
        return Logger(f'{self.name}.{name}', self.level, self._stream)

    def set_level(self, level) -> None:
        """Set the severity threshold (a name or a number)."""
        self.level = parse_level(level) if isinstance(level, str) else int(level)

    def is_enabled_for(self, level_name: str) -> bool:
        """Whether a message of ``level_name`` would be printed."""
        return LEVELS[level_name] >= self.level

    def log(self, level_name, message, *, once=False, throttle_duration_sec=None,
            skip_first=False):
        """Print ``message`` at ``level_name`` (returns whether it was printed)."""
        if LEVELS[level_name] < self.level:
            return False
        if (once or throttle_duration_sec is not None or skip_first) and \
                not self._let_through(once, throttle_duration_sec, skip_first):
            return False
        stamp = time.time_ns()
        stream = self._stream or sys.stderr
        stream.write(f'[{level_name}] [{stamp // 10**9}.{stamp % 10**9:09d}] '
                     f'[{self.name}]: {message}\n')
        stream.flush()
        return True

    def _let_through(self, once, throttle_s, skip_first):
        """Per call site (file, line) rate limiting, as rclpy's logging options."""
        caller = sys._getframe(3)
        key = (caller.f_code, caller.f_lineno)
        now = time.monotonic()
        last = self._last.get(key)
        if last is None:
            self._last[key] = now
            return not skip_first
        if once or (throttle_s is not None and now - last < throttle_s):
            return False
        self._last[key] = now
        return True

    def debug(self, message, **kwargs):
        """Log at DEBUG."""
        return self.log('DEBUG', message, **kwargs)

    def info(self, message, **kwargs):
        """Log at INFO."""
        return self.log('INFO', message, **kwargs)

    def warn(self, message, **kwargs):
        """Log at WARN."""
        return self.log('WARN', message, **kwargs)

    warning = warn

    def error(self, message, **kwargs):
        """Log at ERROR."""
        return self.log('ERROR', message, **kwargs)

    def fatal(self, message, **kwargs):
        """Log at FATAL."""
        return self.log('FATAL', message, **kwargs)


def level_for(name: str, log_levels: dict) -> int:
    """Severity for logger ``name`` from ``--log-level`` rules (default INFO)."""
    text = log_levels.get(name, log_levels.get(''))
    return DEFAULT_LEVEL if text is None else parse_level(text)
