"""Helpers for tests of code that talks over the middleware.

Every test gets its own non-zero DDS domain, derived from its name, in 1..101 (the range
ROS 2 recommends: its ports stay below Linux's ephemeral port range) and loopback-only
discovery, so parallel test runs and anything else on the host stay apart; the graph tests
run once per available backend (Cyclone DDS always, rclpy where it is installed).
"""

import zlib

from hlwnet_ros.middleware import backend

FIRST_DOMAIN, LAST_DOMAIN = 1, 101


def domain_for(test_name: str) -> int:
    """A stable domain id in 1..101 for ``test_name``."""
    span = LAST_DOMAIN - FIRST_DOMAIN + 1
    return FIRST_DOMAIN + zlib.crc32(test_name.encode()) % span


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
