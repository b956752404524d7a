"""flake8 over the package and the tests, as ament_flake8 runs it (setup.cfg [flake8])."""

import pytest

main_with_errors = pytest.importorskip('ament_flake8.main').main_with_errors


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(repo_root, monkeypatch):
    """No flake8 error in hlwnet_ros/, test/ and setup.py."""
    monkeypatch.chdir(repo_root)
    rc, errors = main_with_errors(argv=['--config', 'setup.cfg', 'hlwnet_ros', 'test',
                                        'setup.py'])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
