"""Output folders: nothing written before is deleted or replaced unless ``--overwrite``.

Each refusal is checked byte for byte (md5 of every file before and after) on a real
previous run folder: an engine-recorded bag with the files ``hlwnet run`` puts beside it.
"""

import hashlib

import pytest

from hlwnet_ros.bags.engine_bag import record_engine_run
from hlwnet_ros.cli.main import main
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.output_folder import check_files_free, claim_run_folder

RUN = ['run', '--ues', '2', '--policy', 'sss-ttt', '--duration', '0.1', '--quiet',
       '--set', 'lifi_grid=1']


def _md5s(folder):
    return {str(p.relative_to(folder)): hashlib.md5(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob('*')) if p.is_file()}


@pytest.fixture
def previous_run(tmp_path):
    """A folder laid out as ``hlwnet run`` leaves it: bag, summary, params, logs."""
    folder = tmp_path / 'run1'
    record_engine_run(RunConfig(policy='sss-ttt', ues=2, duration_s=0.2, seed=1), folder)
    (folder / 'params.yaml').write_text('/**:\n  ros__parameters: {seed: 1}\n')
    (folder / 'room_sim.json').write_text('{"lockstep_wall_s": 1.0}\n')
    (folder / 'logs').mkdir()
    (folder / 'logs' / 'room_sim.log').write_text('room_sim: done\n')
    return folder


def test_run_into_a_previous_run_changes_no_byte(previous_run, capsys):
    before = _md5s(previous_run)
    assert main(RUN + ['--out', str(previous_run)]) == 2
    err = capsys.readouterr().err
    assert 'is not empty' in err and '--overwrite' in err and 'Traceback' not in err
    assert _md5s(previous_run) == before


def test_run_into_a_foreign_folder_is_refused_even_with_overwrite(tmp_path, capsys):
    mine = tmp_path / 'thesis'
    mine.mkdir()
    (mine / 'chapter1.tex').write_text('precious')
    before = _md5s(mine)
    assert main(RUN + ['--out', str(mine)]) == 2
    assert main(RUN + ['--out', str(mine), '--overwrite']) == 2
    assert 'no previous run' in capsys.readouterr().err
    assert _md5s(mine) == before


@pytest.mark.parametrize('where', ['/proc/hlwnet_out', 'a_file/sub', 'a_file'])
def test_run_into_an_unwritable_place_is_a_usage_error(tmp_path, monkeypatch, capsys, where):
    monkeypatch.chdir(tmp_path)
    (tmp_path / 'a_file').write_text('x')
    assert main(RUN + ['--out', where]) == 2
    err = capsys.readouterr().err
    assert where in err and 'Traceback' not in err
    assert (tmp_path / 'a_file').read_text() == 'x'


def test_overwrite_replaces_the_whole_previous_run(previous_run):
    told = []
    claim_run_folder(previous_run, overwrite=True, log=told.append)
    assert list(previous_run.iterdir()) == []
    assert len(told) == 1 and 'replacing the previous run' in told[0]


def test_overwrite_never_empties_the_current_folder(previous_run, monkeypatch):
    monkeypatch.chdir(previous_run)
    before = _md5s(previous_run)
    with pytest.raises(ConfigError, match='current folder'):
        claim_run_folder('.', overwrite=True)
    assert _md5s(previous_run) == before


def test_plot_over_existing_pictures(previous_run, tmp_path, capsys):
    out = tmp_path / 'pictures'
    out.mkdir()
    (out / 'room.png').write_bytes(b'old picture')
    (out / 'notes.txt').write_text('keep me')
    before = _md5s(out)
    assert main(['plot', str(previous_run), '--out', str(out), '--no-gif']) == 2
    err = capsys.readouterr().err
    assert 'room.png' in err and '--overwrite' in err and 'Traceback' not in err
    assert _md5s(out) == before
    assert main(['plot', str(previous_run), '--out', str(out / 'notes.txt')]) == 2
    assert main(['plot', str(previous_run), '--out', str(out), '--no-gif', '--overwrite']) == 0
    assert (out / 'room.png').read_bytes() != b'old picture'
    assert (out / 'notes.txt').read_text() == 'keep me'


def test_a_folder_where_a_file_goes_is_refused_even_with_overwrite(tmp_path):
    (tmp_path / 'room.png').mkdir()
    with pytest.raises(ConfigError, match='is a folder'):
        check_files_free([tmp_path / 'room.png'], overwrite=True)
