"""``hlwnet`` dispatcher and ``hlwnet scenario list|show``."""

import dataclasses
import json
import subprocess
import sys
import types
from pathlib import Path

import pytest
import yaml

import hlwnet_ros
from hlwnet_ros.cli import main as cli_main
from hlwnet_ros.errors import ConfigError, HlwnetError, ModelFileError
from hlwnet_ros.scenario import PRESETS, Scenario, allowed_values, field_docs, load_scenario

FIELDS = [f.name for f in dataclasses.fields(Scenario)]
HEAVY_MODULES = ('numba', 'torch', 'scipy', 'matplotlib', 'cyclonedds', 'rosbags', 'mcap')


def run(capsys, *argv):
    """Run ``hlwnet argv`` in-process; return (exit code, stdout, stderr)."""
    code = cli_main.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_list_names_every_preset(capsys):
    code, out, _ = run(capsys, 'scenario', 'list')
    assert code == 0
    listed = [line.split()[0] for line in out.splitlines()]
    assert listed == list(PRESETS)


@pytest.mark.parametrize('preset', sorted(PRESETS))
def test_show_prints_every_field_value_range_and_doc(capsys, preset):
    code, out, _ = run(capsys, 'scenario', 'show', preset)
    assert code == 0
    scenario = PRESETS[preset]
    lines = out.splitlines()
    for name in FIELDS:
        line = next(line for line in lines if line.startswith(f'{name} = '))
        assert f'{getattr(scenario, name)!r}' in line
        assert f'allowed: {allowed_values(name)}' in line
    flat = ' '.join(out.split())
    for doc in field_docs().values():
        assert doc in flat


def test_show_marks_fields_that_differ_from_ji2024(capsys):
    _, out, _ = run(capsys, 'scenario', 'show', 'paper')
    marked = {line.split(' = ')[0] for line in out.splitlines() if '(ji2024: ' in line}
    ji2024, paper = PRESETS['ji2024'], PRESETS['paper']
    differ = {n for n in FIELDS if n != 'name' and getattr(paper, n) != getattr(ji2024, n)}
    assert marked == differ and differ


def test_show_applies_set_overrides(capsys):
    code, out, _ = run(capsys, 'scenario', 'show', 'ji2024', '--set', 'step_s=0.001',
                       '--set', 'allocation=pf')
    assert code == 0
    assert any(line.startswith('step_s = 0.001 ') and '(ji2024: 0.01)' in line
               for line in out.splitlines())
    assert "allocation = 'pf'" in out


@pytest.mark.parametrize('override, field', [('step_s=5', 'step_s'),
                                             ('lifi_capacity=bogus', 'lifi_capacity'),
                                             ('no_such_field=1', 'no_such_field'),
                                             ('lifi_grid=2.5', 'lifi_grid')])
def test_bad_override_exits_2_naming_the_field(capsys, override, field):
    code, out, err = run(capsys, 'scenario', 'show', 'ji2024', '--set', override)
    assert code == 2 and out == ''
    assert err.startswith('hlwnet: error: ') and field in err


def test_unknown_scenario_exits_2(capsys):
    code, _, err = run(capsys, 'scenario', 'show', 'nonexistent_preset')
    assert code == 2 and 'nonexistent_preset' in err


def test_show_yaml_file(capsys, tmp_path):
    path = tmp_path / 'mine.yaml'
    path.write_text('base: paper\nwifi_tx_power_dbm: 10\n')
    code, out, _ = run(capsys, 'scenario', 'show', str(path), '--set', 'lifi_grid=3')
    assert code == 0
    assert out.startswith('scenario mine: 9 LiFi APs')
    assert 'wifi_tx_power_dbm = 10.0 ' in out and "lifi_capacity = 'paper'" in out


def test_shipped_config_example_loads(repo_root, capsys):
    code, out, _ = run(capsys, 'scenario', 'show', str(repo_root / 'config/paper_strict.yaml'))
    assert code == 0 and 'step_s = 0.001 ' in out


@pytest.mark.parametrize('preset', sorted(PRESETS))
def test_yaml_output_loads_back_to_the_same_scenario(capsys, tmp_path, preset):
    code, out, _ = run(capsys, 'scenario', 'show', preset, '--set', 'sss_ttt_s=0.32',
                       '--format', 'yaml')
    assert code == 0
    path = tmp_path / 'dump.yaml'
    path.write_text(out)
    expected = PRESETS[preset].replace(sss_ttt_s=0.32)
    assert load_scenario(str(path)) == expected


def test_json_output_is_the_scenario_dict(capsys):
    code, out, _ = run(capsys, 'scenario', 'show', 'paper', '--format', 'json')
    assert code == 0 and json.loads(out) == PRESETS['paper'].to_dict()


def test_scenario_without_action_prints_help_and_exits_2(capsys):
    code, out, err = run(capsys, 'scenario')
    assert code == 2 and 'list' in err and 'show' in err


def test_top_level_help_lists_every_command(capsys):
    code, out, _ = run(capsys, '--help')
    assert code == 0 and 'examples:' in out
    for module in cli_main.COMMANDS:
        assert module.rsplit('.', 1)[1] in out


def test_version(capsys):
    code, out, _ = run(capsys, '--version')
    assert code == 0 and out.strip() == f'hlwnet {hlwnet_ros.__version__}'


def test_no_command_and_bad_command_exit_2(capsys):
    assert run(capsys)[0] == 2
    code, _, err = run(capsys, 'frobnicate')
    assert code == 2 and 'invalid choice' in err


def test_commands_match_the_cli_modules(repo_root):
    present = {p.stem for p in (repo_root / 'hlwnet_ros' / 'cli').glob('*.py')}
    present -= {'__init__', 'main'}
    listed = {m.rsplit('.', 1)[1] for m in cli_main.COMMANDS}
    assert listed == present, 'add new sub-command modules to COMMANDS in cli/main.py'


@pytest.fixture
def boom_command(monkeypatch):
    """A fake sub-command ``boom KIND`` raising the exception named by KIND."""
    raised = {'config': ConfigError('bad field x'), 'model': ModelFileError('no weights'),
              'generic': HlwnetError('broken'), 'interrupt': KeyboardInterrupt()}

    def add_parser(subparsers):
        p = subparsers.add_parser('boom', help='raise an error')
        p.add_argument('kind', choices=sorted(raised))
        p.set_defaults(func=lambda args: (_ for _ in ()).throw(raised[args.kind]))

    module = types.ModuleType('fake_boom_cli')
    module.add_parser = add_parser
    monkeypatch.setitem(sys.modules, 'fake_boom_cli', module)
    monkeypatch.setattr(cli_main, 'COMMANDS', cli_main.COMMANDS + ('fake_boom_cli',))


@pytest.mark.parametrize('kind, code', [('config', 2), ('model', 2), ('generic', 1),
                                        ('interrupt', 130)])
def test_errors_map_to_exit_codes(capsys, boom_command, kind, code):
    got, _, err = run(capsys, 'boom', kind)
    assert got == code
    assert err.startswith('hlwnet: error: ') or kind == 'interrupt'


def test_python_m_and_light_imports(repo_root):
    code = ('import sys; from hlwnet_ros.cli.main import build_parser; build_parser(); '
            f'print([m for m in {HEAVY_MODULES!r} if m in sys.modules])')
    done = subprocess.run([sys.executable, '-c', code], cwd=repo_root, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == '[]', 'heavy imports at the top of a CLI module'
    done = subprocess.run([sys.executable, '-m', 'hlwnet_ros', 'scenario', 'list'],
                          cwd=Path(repo_root), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and 'ji2024' in done.stdout


def test_yaml_is_what_pyyaml_reads(capsys):
    _, out, _ = run(capsys, 'scenario', 'show', 'ji2024', '--format', 'yaml')
    assert list(yaml.safe_load(out)) == FIELDS
