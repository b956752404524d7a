"""Shared pytest set-up: the repository on ``sys.path``, path fixtures, linter markers."""

import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent

if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))


def pytest_configure(config):
    """Register the ament-style markers so ``-m linter`` works and nothing warns."""
    config.addinivalue_line('markers', 'linter: marks tests as linter checks')
    config.addinivalue_line('markers', 'flake8: marks tests checking for flake8 compliance')
    config.addinivalue_line('markers', 'pep257: marks tests checking for PEP 257 compliance')
    config.addinivalue_line('markers', 'copyright: marks tests checking copyright headers')


@pytest.fixture(scope='session')
def repo_root() -> Path:
    """The repository root (the folder holding setup.py and package.xml)."""
    return REPO_ROOT


@pytest.fixture(scope='session')
def shared_reference(repo_root) -> Path:
    """``shared/reference`` beside the repository (the SINR oracle and the spec live there)."""
    return Path(repo_root).parent / 'shared' / 'reference'


@pytest.fixture
def domain(monkeypatch, request):
    """A DDS domain of this test's own, with loopback discovery (the graph tests).

    In a module with ``EVERY_BACKEND = True`` the test runs once per available backend
    (``HLWNET_MIDDLEWARE`` set to it; the test id names it); elsewhere on ``auto``.
    """
    from hlwnet_ros.middleware import backend
    from hlwnet_ros.middleware.testing import isolate
    chosen = getattr(request, 'param', None)
    domain_id = isolate(monkeypatch, request.node.name)
    if chosen is None:
        yield domain_id
        return
    with backend.using(chosen):  # this process's nodes, probe and bindings on it too
        yield domain_id


def pytest_generate_tests(metafunc):
    """Graph test modules that say ``EVERY_BACKEND = True`` run on each backend."""
    if getattr(metafunc.module, 'EVERY_BACKEND', False) and 'domain' in metafunc.fixturenames:
        metafunc.parametrize('domain', _backends(), indirect=True)


def _backends():
    from hlwnet_ros.middleware.testing import available_backends
    return available_backends()


@pytest.fixture(params=_backends())
def mw(request, monkeypatch):
    """The middleware backend module (each available one), on this test's own domain."""
    from hlwnet_ros.middleware import backend
    from hlwnet_ros.middleware.testing import isolate
    isolate(monkeypatch, request.node.name)
    with backend.using(request.param):  # shuts the backend down on the way out
        yield backend.load(request.param)
