"""``hlwnet simulate``: outputs, summary, reproducibility and bad input (exit code 2)."""

import argparse
import json
import sys

import numpy as np
import pytest

from hlwnet_ros.cli import main as cli_main
from hlwnet_ros.cli import simulate
from hlwnet_ros.engine.trace import read_trace
from hlwnet_ros.errors import HlwnetError

BASE = ['--ues', '8', '--duration', '0.5', '--workers', '1', '--quiet']


def run_cli(argv) -> int:
    """``hlwnet simulate ARGV`` through the dispatcher (or the same handling if not wired)."""
    if 'hlwnet_ros.cli.simulate' in cli_main.COMMANDS:
        return cli_main.main(['simulate', *argv])
    parser = argparse.ArgumentParser(prog='hlwnet')
    simulate.add_parser(parser.add_subparsers())
    try:
        args = parser.parse_args(['simulate', *argv])
    except SystemExit as stop:
        return stop.code
    try:
        return args.func(args)
    except HlwnetError as err:
        print(f'hlwnet: error: {err}', file=sys.stderr)
        return err.exit_code


def test_json_trace_and_summary(tmp_path, capsys):
    out, trace = tmp_path / 'out.json', tmp_path / 'out.npz'
    argv = ['--policy', 'gt', '--interval', '0.1', '--ues', '8', '--duration', '0.5',
            '--seed', '3', '--trials', '2', '--workers', '1', '--speed', '2',
            '--json', str(out), '--trace', str(trace), '--set', 'allocation=pf']
    assert run_cli(argv) == 0
    summary = capsys.readouterr().out
    assert 'throughput' in summary and 'Mbps' in summary and 'LB executions' in summary
    doc = json.loads(out.read_text())
    assert len(doc['per_ue_throughput_mbps']) == 8
    assert [t['seed'] for t in doc['trials']] == [3, 4]
    assert doc['config']['scenario']['allocation'] == 'pf'
    assert doc['config']['speed_mps'] == 2.0
    assert doc['lb_executions_per_ue'] == pytest.approx(5.0)
    assert doc['mean_update_interval_s'] == pytest.approx(0.1)
    assert doc['throughput_ci95_mbps'] > 0.0
    data = read_trace(str(trace))
    assert data['association'].shape == (2, 50, 8)
    assert data['positions'].shape == (2, 50, 8, 2)
    assert list(data['seeds']) == [3, 4]
    mean = data['throughput_mbps'].sum(axis=2).mean(axis=1).mean()
    assert doc['throughput_mbps'] == pytest.approx(mean)
    assert np.all(data['association'] >= 0)


def test_same_arguments_same_json(tmp_path):
    docs = []
    for name in ('a.json', 'b.json'):
        path = tmp_path / name
        assert run_cli(['--policy', 'sss', '--interval', '0.2', *BASE, '--json', str(path)]) == 0
        doc = json.loads(path.read_text())
        doc.pop('decision_runtime_s')
        for trial in doc['trials']:
            trial.pop('decision_runtime_s')
        docs.append(doc)
    assert docs[0] == docs[1]


def test_user_centric_policy_runs_without_interval(tmp_path):
    path = tmp_path / 'ttt.json'
    assert run_cli(['--policy', 'sss-ttt', *BASE, '--json', str(path)]) == 0
    assert json.loads(path.read_text())['config']['interval_s'] is None


@pytest.mark.parametrize('criterion', ['paper', 'ji2024'])
def test_msnn_criterion_flag_equals_the_option(tmp_path, criterion):
    runs = {}
    for name, extra in (('flag', ['--msnn-criterion', criterion]),
                        ('option', ['--option', f'msnn_criterion={criterion}'])):
        path = tmp_path / f'{name}.json'
        assert run_cli(['--policy', 'ms-atcnn', '--speed', '5', *BASE, *extra,
                        '--json', str(path)]) == 0
        runs[name] = json.loads(path.read_text())
    assert runs['flag']['config']['policy_options'] == {'msnn_criterion': criterion}
    assert runs['flag']['throughput_mbps'] == runs['option']['throughput_mbps']
    assert runs['flag']['mean_update_interval_s'] == runs['option']['mean_update_interval_s']


@pytest.mark.parametrize('argv, needle', [
    (['--policy', 'gt', '--interval', '0.4', '--ues', '-3'], '--ues'),
    (['--policy', 'no-such-policy', '--interval', '0.4'], 'no-such-policy'),
    (['--policy', 'gt', '--interval', '0.4', '--speed', '7'], '--speed'),
    (['--policy', 'gt', '--interval', '0.4', '--speed', '0'], '--speed'),
    (['--policy', 'gt'], '--interval'),
    (['--policy', 'sss-ttt', '--interval', '0.4'], '--interval'),
    (['--policy', 'gt', '--interval', '0.001'], '--interval'),
    (['--policy', 'gt', '--interval', '0.4', '--duration', '-1'], '--duration'),
    (['--policy', 'gt', '--interval', '0.4', '--mobility', 'teleport'], '--mobility'),
    (['--policy', 'gt', '--interval', '0.4', '--trials', '0'], '--trials'),
    (['--policy', 'gt', '--interval', '0.4', '--set', 'no_field=1'], 'no_field'),
    (['--policy', 'gt', '--interval', '0.4', '--option', 'novalue'], '--option'),
    (['--policy', 'ms-atcnn', '--msnn-criterion', 'ji2024', '--option',
      'msnn_criterion=paper'], '--msnn-criterion'),
    (['--policy', 'ms-atcnn', '--msnn-criterion', 'nope'], '--msnn-criterion'),
])
def test_bad_input_names_the_problem(argv, needle, capsys):
    assert run_cli(argv + ['--quiet']) == 2
    assert needle in capsys.readouterr().err


def test_malformed_yaml_scenario(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('room_length_m: [1, 2\n  : : :\n')
    assert run_cli(['--scenario', str(bad), '--policy', 'sss', '--interval', '0.2',
                    '--quiet']) == 2
    assert 'bad.yaml' in capsys.readouterr().err


def test_unwritable_json_is_a_config_error(tmp_path, capsys):
    target = tmp_path / 'missing' / 'out.json'
    assert run_cli(['--policy', 'sss', '--interval', '0.2', *BASE, '--json', str(target)]) == 2
    assert '--json' in capsys.readouterr().err
