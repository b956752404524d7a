"""The per-test domain ids, and HLWNET_TEST_DOMAINS for two test runs on one host."""

import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware.testing import domain_for


def test_default_range_is_ros_recommended(monkeypatch):
    monkeypatch.delenv('HLWNET_TEST_DOMAINS', raising=False)
    ids = {domain_for(f'test_{i}') for i in range(2000)}
    assert min(ids) == 1 and max(ids) == 101


def test_named_range_is_kept(monkeypatch):
    monkeypatch.setenv('HLWNET_TEST_DOMAINS', '40-49')
    ids = {domain_for(f'test_{i}') for i in range(500)}
    assert ids == set(range(40, 50))


@pytest.mark.parametrize('spec', ['40', '50-40', '0-10', '90-120', 'a-b'])
def test_bad_range_is_named(monkeypatch, spec):
    monkeypatch.setenv('HLWNET_TEST_DOMAINS', spec)
    with pytest.raises(ConfigError, match='HLWNET_TEST_DOMAINS'):
        domain_for('test_x')
