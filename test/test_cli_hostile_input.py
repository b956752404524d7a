"""Careless or hostile input to the CLI: one clear line and exit 2, never a traceback.

Each case is the command line a user typed (issue 14's list); the commands run in-process
through ``hlwnet``'s own ``main`` and fail before any simulation, graph or file output.
"""

import re
import sys
from pathlib import Path

import pytest

from hlwnet_ros.cli.main import main
from hlwnet_ros.errors import ConfigError

SIM = ['simulate', '--policy', 'sss', '--interval', '0.5', '--ues', '2', '--duration', '0.1']
RUN = ['run', '--policy', 'sss-ttt', '--ues', '2', '--duration', '0.1', '--quiet']
SECRET = 'hunter2-do-not-echo'

FILES = {
    'binary.yaml': bytes(range(128, 256)) * 4,
    'duplicate.yaml': b'lifi_grid: 2\nrate_mean_mbps: 50\nlifi_grid: 3\n',
    'broken.yaml': f'password: {SECRET}\n  : [unclosed\n'.encode(),
    'far_wifi.yaml': b'wifi_x_m: 100\n',
    'python_tag.yaml': b'!!python/object/apply:os.system ["echo pwned"]\n',
}


@pytest.fixture
def files(tmp_path):
    for name, data in FILES.items():
        (tmp_path / name).write_bytes(data)
    return tmp_path


def _fails_cleanly(argv, capsys, *needles):
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert 'Traceback' not in err and err.count('\n') == 1, err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


@pytest.mark.parametrize('command', [SIM, RUN], ids=['simulate', 'run'])
@pytest.mark.parametrize('name, needle', [
    ('binary.yaml', 'is not UTF-8 text'),
    ('duplicate.yaml', "key 'lifi_grid' appears twice (line 3)"),
    ('broken.yaml', 'is not valid YAML at line 2'),
    ('far_wifi.yaml', 'wifi_x_m = 100 m puts it outside the room (room_length_m 10 m)'),
    ('python_tag.yaml', 'is not valid YAML'),
])
def test_bad_scenario_files(files, capsys, command, name, needle, tmp_path):
    out = ['--out', str(tmp_path / 'out')] if command is RUN else []
    err = _fails_cleanly(command + out + ['--scenario', str(files / name)], capsys, needle)
    assert SECRET not in err and 'pwned' not in err.replace('os.system', '')
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('argv, needle', [
    (['--set', 'wifi_y_m=40'], 'wifi_y_m = 40 m puts it outside the room'),
    (['--set', 'wifi_height_m=5'], 'wifi_height_m = 5 m puts it outside the room'),
    (['--set', 'lifi_height_m=4'], 'lifi_height_m = 4 m puts it outside the room'),
    (['--set', 'ue_height_m=1', '--set', 'lifi_height_m=1'], 'must be below lifi_height_m'),
    (['--option', 'foo=bar'], "--option foo: not an option of policy 'sss' (it takes none)"),
])
def test_bad_simulate_values(capsys, argv, needle):
    _fails_cleanly(SIM + argv, capsys, needle)


@pytest.mark.parametrize('argv, needle', [
    (['--step-timeout', 'inf'], '--step-timeout must be at most 3600 seconds'),
    (['--step-timeout', 'nan'], '--step-timeout must be > 0'),
    (['--discovery-timeout', '1e9'], '--discovery-timeout must be at most'),
    (['--run-timeout', 'inf'], '--run-timeout must be at most'),
    (['--mode', 'realtime', '--rtf', '1e308'], '--rtf must be in [0.001, 1000]'),
    (['--mode', 'realtime', '--rtf', '1e-9'], '--rtf must be in'),
    (['--mode', 'realtime', '--rtf', 'nan'], '--rtf must be in'),
    (['--option', 'foo=bar'], "--option foo: not an option of policy 'sss-ttt'"),
    (['--policy', 'ms-atcnn', '--option', 'msnn_critrion=ji2024'],
     "msnn_critrion: not an option of policy 'ms-atcnn' (its options: atcnn_model, "
     'msnn_criterion, msnn_models)'),
    (['--policy', 'gt', '--interval', '0.5', '--msnn-criterion', 'ji2024'], 'msnn_criterion'),
    (['--ues', '500'], 'use --compose'),
])
def test_bad_run_values_refused_before_anything_starts(tmp_path, capsys, argv, needle):
    _fails_cleanly(RUN + ['--out', str(tmp_path / 'out')] + argv, capsys, needle)
    assert not (tmp_path / 'out').exists()


def test_memory_capacity_is_checked_against_what_is_available():
    from hlwnet_ros.graph.capacity import check_capacity, estimated_rss_mb
    kinds = ['room_sim', 'metrics_recorder'] + ['access_point'] * 17 + ['ue_agent'] * 80
    need = estimated_rss_mb(kinds, 'cyclonedds')
    assert need == 140 + 130 + 17 * 60 + 80 * 65
    check_capacity(kinds, 'cyclonedds', memory_mb=need / 0.8 + 1)
    with pytest.raises(ConfigError, match='use --compose'):
        check_capacity(kinds, 'cyclonedds', memory_mb=need / 0.8 - 1)
    with pytest.raises(ConfigError, match='DDS participants'):
        check_capacity(kinds + ['ue_agent'] * 40, 'cyclonedds', memory_mb=1e9)
    check_capacity(['hlwnet_compose'], 'rclpy', memory_mb=1e4)  # --compose: one process


def test_policy_options_match_what_the_code_reads():
    """Each policy's accepted --option keys are the keys its module and deciders look up."""
    from hlwnet_ros.policies import registry
    root = Path(registry.__file__).resolve().parents[1]
    read = set()
    for path in [*root.glob('policies/*.py'), root / 'nodes' / 'deciders.py',
                 root / 'nodes' / 'access_point.py']:
        read |= set(re.findall(r"options\.get\('(\w+)'", path.read_text()))
    listed = {k for keys in registry.POLICY_OPTIONS.values() for k in keys}
    assert listed == read
    assert set(registry.POLICY_OPTIONS) == set(registry.POLICIES)


def test_replay_of_a_topic_the_bag_lacks(tmp_path, capsys):
    from hlwnet_ros.bags.engine_bag import record_engine_run
    from hlwnet_ros.engine.run_config import RunConfig
    record_engine_run(RunConfig(policy='sss', interval_s=0.1, ues=1, duration_s=0.05),
                      tmp_path / 'bag')
    _fails_cleanly(['replay', str(tmp_path / 'bag'), '--topics', '/clock', '/nonexistent'],
                   capsys, '--topics: /nonexistent not in')


def test_bench_without_torch_skips_the_torch_rows(monkeypatch, capsys):
    """As in `make demo`'s venv: torch is absent, the numpy rows still run."""
    monkeypatch.setitem(sys.modules, 'torch', None)  # `import torch` raises ImportError
    from hlwnet_ros.bench import msnn
    monkeypatch.setattr(msnn, '_engine_row', lambda quick: [])  # a 10 s run: not the point
    assert main(['bench', 'atcnn', 'msnn', '--quick']) == 0
    out, err = capsys.readouterr()
    names = [line.split()[0] for line in out.splitlines()[1:]]
    assert names == ['atcnn-single', 'atcnn-single', 'atcnn-batched', 'msnn-single',
                     'msnn-batched']
    assert err.count('torch is not installed') == 2 and 'Traceback' not in err
    assert '-torch' not in out
