"""pep257 docstring checks over the package and the tests, run through ament_pep257.

The ament convention (summary on the second line, numpy-style section underlines) contradicts
the project's Google-style docstrings, so the checks use pydocstyle's ``google`` convention.
Like ament, missing docstrings of packages, magic methods, nested classes and ``__init__``
are not errors; test modules need no docstring per test (the test names say what they do).
"""

import pytest

main = pytest.importorskip('ament_pep257.main').main

NOT_REQUIRED = ['D104', 'D105', 'D106', 'D107']
TESTS_NOT_REQUIRED = ['D100', 'D101', 'D102', 'D103'] + NOT_REQUIRED


@pytest.mark.linter
@pytest.mark.pep257
@pytest.mark.parametrize('folder, ignored', [('hlwnet_ros', NOT_REQUIRED),
                                             ('test', TESTS_NOT_REQUIRED)])
def test_pep257(repo_root, monkeypatch, folder, ignored):
    """No pydocstyle error (Google convention) in ``folder``."""
    monkeypatch.chdir(repo_root)
    rc = main(argv=['--convention', 'google', '--add-ignore', *ignored, '--', folder])
    assert rc == 0, 'Found code style errors / warnings'
