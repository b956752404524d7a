"""``hlwnet run`` and ``hlwnet check``: flags shared with ``hlwnet simulate``, validation."""

import argparse
import subprocess
import sys

import pytest

from hlwnet_ros.cli import check as check_cmd
from hlwnet_ros.cli import run as run_cmd
from hlwnet_ros.cli import simulate as simulate_cmd
from hlwnet_ros.errors import ConfigError


def _parser(module):
    parser = argparse.ArgumentParser(prog='hlwnet')
    sub = parser.add_subparsers()
    module.add_parser(sub)
    return parser, sub.choices


def _actions(module, name):
    _, choices = _parser(module)
    return {a.option_strings[0]: a for a in choices[name]._actions if a.option_strings}


def test_run_takes_simulates_flags_with_the_same_defaults():
    """Same scenario, policy, mobility, seed and condition flags; only --ues differs."""
    run, sim = _actions(run_cmd, 'run'), _actions(simulate_cmd, 'simulate')
    for flag in run_cmd.SHARED_FLAGS:
        a, b = run[flag], sim[flag]
        assert (a.dest, a.type, a.choices, a.required) == (b.dest, b.type, b.choices,
                                                           b.required), flag
        if flag != '--ues':
            assert a.default == b.default, flag
    assert run['--ues'].default == 20 and run['--mode'].default == 'lockstep'


def _args(*argv):
    parser, _ = _parser(run_cmd)
    return parser.parse_args(['run', *argv])


def test_run_validates_like_simulate_before_starting_anything():
    with pytest.raises(ConfigError, match='--interval does not apply'):
        run_cmd.build_config(_args('--policy', 'ms-atcnn', '--interval', '0.5'))
    with pytest.raises(ConfigError, match='--ues = 0 is out of range'):
        run_cmd.build_config(_args('--policy', 'sss-ttt', '--ues', '0'))
    with pytest.raises(ConfigError, match='--step-timeout must be > 0'):
        run_cmd.options_from(_args('--policy', 'gt', '--step-timeout', '0'))
    cfg = run_cmd.build_config(_args('--policy', 'gt', '--interval', '0.44', '--seed', '4'))
    assert (cfg.ues, cfg.seed, cfg.trials, cfg.condition_info) == (20, 4, 1, 'oracle')


def test_out_must_be_a_folder(tmp_path):
    (tmp_path / 'file').write_text('x')
    with pytest.raises(ConfigError, match='is not a folder'):
        run_cmd.options_from(_args('--policy', 'gt', '--out', str(tmp_path / 'file')))
    opts = run_cmd.options_from(_args('--policy', 'gt', '--out', str(tmp_path / 'r'),
                                      '--compose'))
    assert opts.compose and opts.out_dir == str(tmp_path / 'r')


def test_check_has_a_graph_target():
    parser, _ = _parser(check_cmd)
    args = parser.parse_args(['check', 'graph', '--ues', '3', '--compose'])
    assert (args.ues, args.policy, args.compose) == (3, 'gt', True)


def test_cli_modules_import_light():
    """`hlwnet --help` stays fast: run/check import neither numpy nor the middleware."""
    code = ('import sys, hlwnet_ros.cli.run, hlwnet_ros.cli.check; '
            'print(sorted(m for m in ("numpy", "cyclonedds", "numba") if m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60, check=True)
    assert out.stdout.strip() == '[]'
