"""Smoke test of ``hlwnet experiment signalling --quick``: its four files and the cache."""

import json

from hlwnet_ros.cli import experiment as experiment_cmd
from hlwnet_ros.cli import main as cli_main
from hlwnet_ros.experiments import EXPERIMENTS
from hlwnet_ros.experiments import signalling
from hlwnet_ros.middleware.testing import isolate


def test_quick_signalling_sweep_writes_its_files_and_caches(monkeypatch, request, tmp_path):
    isolate(monkeypatch, request.node.name)
    out, cache = tmp_path / 'out', tmp_path / 'cache'
    argv = ['experiment', 'signalling', '--quick', '--out', str(out), '--cache-dir',
            str(cache), '--quiet']
    assert cli_main.main(argv) == 0
    doc = json.loads((out / 'signalling.json').read_text())
    assert set(doc) >= {'series', 'paper', 'config', 'handovers'} and doc['paper'] == {}
    assert list(doc['series']) == list(signalling.SERIES) == list(doc['handovers'])
    for name, block in doc['series'].items():
        assert block['x'] == [0, 200] and all(y > 0 for y in block['y']), name
        assert len(block['handovers_per_ue_per_s']) == 2
    assert doc['graph_runs'] == 6 and doc['cached_runs'] == 0 and doc['quick'] is True
    for suffix in ('csv', 'png', 'md'):
        assert (out / f'signalling.{suffix}').stat().st_size > 0
    assert doc['title'] in (out / 'signalling.md').read_text()
    assert cli_main.main(argv) == 0  # the second time every run comes from the cache
    again = json.loads((out / 'signalling.json').read_text())
    assert again['cached_runs'] == 6 and again['graph_runs'] == 0
    assert again['series'] == doc['series']


def test_signalling_is_registered_and_part_of_all():
    """``all`` (make paper) runs NAMES: about 8 of its 60 minutes go to this sweep."""
    assert 'signalling' in EXPERIMENTS and 'signalling' in experiment_cmd.NAMES
