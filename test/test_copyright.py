"""ament_copyright check; skipped where ament_copyright is absent (it is not on PyPI)."""

import pytest

main = pytest.importorskip('ament_copyright.main').main


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright(repo_root, monkeypatch):
    """Every source file carries an Apache-2.0 licence header."""
    monkeypatch.chdir(repo_root)
    rc = main(argv=['hlwnet_ros', 'test'])
    assert rc == 0, 'Found errors'
