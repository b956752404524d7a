"""Which middleware backend this process uses: rclpy when importable, else Cyclone DDS.

``HLWNET_MIDDLEWARE=auto|rclpy|cyclonedds`` selects (default ``auto``). The choice is made
without importing rclpy (``importlib.util.find_spec``), so asking is cheap.
"""

import importlib
import importlib.util
import os

from hlwnet_ros.errors import ConfigError

ENV = 'HLWNET_MIDDLEWARE'
CHOICES = ('auto', 'rclpy', 'cyclonedds')
MODULES = {'rclpy': 'hlwnet_ros.middleware.rclpy_backend',
           'cyclonedds': 'hlwnet_ros.middleware.cyclone_backend'}


def rclpy_available() -> bool:
    """Whether ``import rclpy`` would find a module (a sourced ROS 2 install)."""
    try:
        return importlib.util.find_spec('rclpy') is not None
    except (ImportError, ValueError):
        return False


def select(environ=None):
    """``(backend name, reason)`` for this process.

    Raises:
        ConfigError: an unknown ``HLWNET_MIDDLEWARE`` value, or ``rclpy`` asked for but
            not importable.
    """
    env = os.environ if environ is None else environ
    choice = env.get(ENV, '').strip().lower() or 'auto'
    if choice not in CHOICES:
        raise ConfigError(f'{ENV} must be one of {", ".join(CHOICES)}; got {env[ENV]!r}')
    have_rclpy = rclpy_available()
    if choice == 'rclpy':
        if not have_rclpy:
            raise ConfigError(f'{ENV}=rclpy but rclpy is not importable: source a ROS 2 Jazzy '
                              'setup.bash, or use HLWNET_MIDDLEWARE=cyclonedds')
        return 'rclpy', f'{ENV}=rclpy'
    if choice == 'cyclonedds':
        return 'cyclonedds', f'{ENV}=cyclonedds'
    if have_rclpy:
        return 'rclpy', f'{ENV}=auto and rclpy is importable'
    return 'cyclonedds', f'{ENV}=auto and rclpy is not importable'


def load(name=None):
    """The backend module (``Node``, ``spin``, ``spin_once``, ``shutdown``, ...)."""
    if name is None:
        name, _ = select()
    return importlib.import_module(MODULES[name])
