"""Flags of the live view and the marker pictures: clear errors (exit 2), nothing started."""

import pytest

from hlwnet_ros.cli.main import main
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.viz.foxglove_server import parse_address


def test_foxglove_addresses():
    """PORT alone binds loopback; HOST:PORT as given; a bad port or empty host is refused."""
    assert parse_address('8765') == ('127.0.0.1', 8765)
    assert parse_address('0.0.0.0:9000') == ('0.0.0.0', 9000)
    for bad in ('x', '70000', ':8765', 'host:'):
        with pytest.raises(ConfigError, match='PORT|HOST'):
            parse_address(bad)


@pytest.mark.parametrize('argv, says', [
    (['run', '--policy', 'sss-ttt', '--no-markers', '--foxglove'], '--no-markers'),
    (['run', '--policy', 'sss-ttt', '--foxglove', 'localhost:http'], 'PORT'),
    (['replay', 'nowhere', '--foxglove', '99999'], 'PORT')])
def test_bad_live_view_flags_exit_2(tmp_path, capsys, argv, says):
    """The error names the flag's problem; no run folder is written."""
    assert main(argv + (['--out', str(tmp_path / 'run')] if argv[0] == 'run' else [])) == 2
    assert says in capsys.readouterr().err
    assert not (tmp_path / 'run').exists()
