"""CI smoke test: every ``hlwnet experiment NAME --quick`` runs and writes its four files.

Series whose model files are not shipped are reported under ``skipped`` instead of failing
(the experiments run with whatever models exist). One cache folder serves the whole module,
as in ``make paper``, so trials shared between experiments run once.
"""

import json

import pytest

from hlwnet_ros.cli import main as cli_main
from hlwnet_ros.cli.experiment import NAMES

# Until cli/main.py lists the sub-command, register it for these tests.


@pytest.fixture(scope='module')
def dirs(tmp_path_factory):
    root = tmp_path_factory.mktemp('experiments')
    return root / 'out', root / 'cache'


def _run(name, out, cache, *extra) -> int:
    return cli_main.main(['experiment', name, '--quick', '--out', str(out), '--cache-dir',
                          str(cache), '--workers', '2', '--quiet', *extra])


@pytest.mark.parametrize('name', NAMES)
def test_quick_experiment_writes_json_csv_png_md(name, dirs):
    out, cache = dirs
    assert _run(name, out, cache) == 0
    doc = json.loads((out / f'{name}.json').read_text())
    assert set(doc) >= {'series', 'paper', 'config', 'claims'}
    assert doc['quick'] is True and doc['config']['version']['package']
    for series, block in doc['series'].items():
        assert len(block['x']) == len(block['y']) == len(block['ci95']) > 0, series
    for series, block in doc['paper'].items():
        assert len(block['x']) == len(block['y']), series
    assert doc['series'] or doc['skipped']
    for suffix in ('csv', 'png', 'md'):
        assert (out / f'{name}.{suffix}').stat().st_size > 0
    assert doc['title'] in (out / f'{name}.md').read_text()


def test_handover_cost_variant_and_the_cache(dirs):
    out, cache = dirs
    assert _run('speed', out, cache) == 0  # all cached by the parametrised run
    assert _run('speed', out, cache, '--handover-cost') == 0
    plain = json.loads((out / 'speed.json').read_text())
    costly = json.loads((out / 'speed-handover-cost.json').read_text())
    assert costly['config']['handover_cost'] is True
    sss, sss_cost = plain['series']['SSS'], costly['series']['SSS']
    assert sss['x'] == sss_cost['x']
    assert all(a >= b for a, b in zip(sss['y'], sss_cost['y']))


def test_reproduction_report_lists_every_experiment(dirs, tmp_path):
    out, _ = dirs
    report = tmp_path / 'REPRODUCTION.md'
    assert cli_main.main(['experiment', 'reproduction', '--out', str(out), '--report',
                          str(report), '--quiet']) == 0
    text = report.read_text()
    assert '## Acceptance gates' in text and 'quick' in text
    for name in ('update-schemes', 'speed', 'ues', 'gap-cdf', 'intervals', 'robustness',
                 'runtime', 'ablation'):
        assert f'(`{name}`)' in text


def test_bad_flags_exit_2(dirs, capsys):
    out, cache = dirs
    assert _run('speed', out, cache, '--trials', '0') == 2
    assert _run('speed', out, cache, '--scheduler', 'nowhere') == 2
    assert cli_main.main(['experiment', 'reproduction', '--out', str(out / 'missing')]) == 2
    assert 'error' in capsys.readouterr().err


def test_a_study_without_paper_numbers_gets_its_series_table():
    from hlwnet_ros.experiments.reproduction import _claims
    doc = {'claims': [], 'series': {'A': {'x': [0, 10], 'y': [900.0, 850.5], 'ci95': [1, 1]},
                                    'B': {'x': [10], 'y': [700.0], 'ci95': [1]}}}
    lines = _claims(doc, gates=True)
    assert '| A | 900 | 850 |' in lines and '| B | - | 700 |' in lines
    assert _claims({'claims': []}, gates=True)[0] == 'No numeric claims (see the figure).'
