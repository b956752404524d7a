"""Helpers for tests of code that talks over the middleware.

Every test gets its own non-zero DDS domain, derived from its name, in 1..101 (the range
ROS 2 recommends: its ports stay below Linux's ephemeral port range) and loopback-only
discovery, so parallel test runs and anything else on the host stay apart; the graph tests
run once per available backend (Cyclone DDS always, rclpy where it is installed).
"""

import os
import zlib

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import backend

FIRST_DOMAIN, LAST_DOMAIN = 1, 101


def domain_range() -> tuple:
    """The domain ids tests may use: 1..101, or ``HLWNET_TEST_DOMAINS=A-B`` inside it.

    Two test runs on one host (two checkouts, say) each name a disjoint range so that the
    same test in both never shares a domain.
    """
    spec = os.environ.get('HLWNET_TEST_DOMAINS', '').strip()
    if not spec:
        return FIRST_DOMAIN, LAST_DOMAIN
    try:
        first, last = (int(part) for part in spec.split('-'))
    except ValueError:
        raise ConfigError(f'HLWNET_TEST_DOMAINS={spec!r}: expected A-B, e.g. 30-60') from None
    if not FIRST_DOMAIN <= first <= last <= LAST_DOMAIN:
        raise ConfigError(f'HLWNET_TEST_DOMAINS={spec!r}: must lie within '
                          f'{FIRST_DOMAIN}-{LAST_DOMAIN}')
    return first, last


def domain_for(test_name: str) -> int:
    """A stable domain id in :func:`domain_range` (1..101 by default) for ``test_name``."""
    first, last = domain_range()
    return first + zlib.crc32(test_name.encode()) % (last - first + 1)


def available_backends():
    """Backends the graph tests can run on here: ``['cyclonedds']`` plus ``'rclpy'``."""
    return ['cyclonedds'] + (['rclpy'] if backend.rclpy_available() else [])


def isolate(monkeypatch, test_name: str) -> int:
    """Give the calling test its own domain and loopback discovery; return the domain."""
    domain = domain_for(test_name)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.delenv('CYCLONEDDS_URI', raising=False)
    monkeypatch.delenv('HLWNET_DDS_PEERS', raising=False)
    monkeypatch.delenv('HLWNET_DDS_INTERFACE', raising=False)
    # rclpy / Fast DDS: this host only (ROS's own switch), no user profile
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_STATIC_PEERS', raising=False)
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE', raising=False)
    return domain
