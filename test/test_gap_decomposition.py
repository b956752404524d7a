"""``hlwnet experiment gap-decomposition``: the chain adds up, the cache answers a rerun."""

import dataclasses
import json

import pytest

from hlwnet_ros.cli import main as cli_main
from hlwnet_ros.experiments import gap_decomposition as gd
from hlwnet_ros.experiments.cache import TrialCache
from hlwnet_ros.experiments.runner import Runner


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    cache = TrialCache(tmp_path_factory.mktemp('gd') / 'cache')
    cfg = gd.Config.quick()
    runner = Runner(workers=2, cache=cache)
    return cfg, cache, gd.run(cfg, runner), runner


def test_the_reference_has_no_gap_and_the_engine_agrees_with_the_replay(quick):
    _, _, doc, _ = quick
    for v, points in doc['frontier'].items():
        assert points[0]['gap_atcnn_pct'] == 0.0, v  # ATCNN@10ms against itself
    for criterion, fidelity in doc['engine_fidelity'].items():
        assert fidelity['runs'] == doc['population']['runs']
        # bit-exact unless ATCNN's batched and one-target passes split a near-tie (on the
        # 200 gap-cdf runs: one run, 0.06 Mbps)
        assert fidelity['max_abs_mbps'] < 0.5 and fidelity['max_abs_interval_ms'] < 1.0


def test_the_chain_adds_up_to_the_measured_gap(quick):
    _, _, doc, _ = quick
    chain = doc['chain'][doc['default_msnn']]
    assert 'parts' in chain, chain
    assert sum(chain['parts'].values()) == pytest.approx(chain['replayed_gap_pct'])
    assert chain['closure_pp'] <= gd.CHAIN_TOLERANCE_PP
    cells = chain['cells']
    assert chain['parts']['d_interaction'] == pytest.approx(
        cells['msnn_atcnn'] - cells['msnn_gt'] - cells['oracle_atcnn'] + cells['oracle_gt'])


def test_oracle_curves_ranking_and_label_rows(quick):
    _, _, doc, _ = quick
    scores = [r['c'] for r in doc['ranking'] if r['c'] is not None]
    # criteria x candidate dG x {2 s cap, none}
    assert scores == sorted(scores) and len(doc['ranking']) == 3 * 4 * 2
    assert {r['cap_s'] for r in doc['ranking']} == {gd.CAP_S, None}
    for criterion, curves in doc['oracle_uncapped'].items():
        assert all(len(curve) == len(gd.DEGRADATIONS) for curve in curves.values())
    for criterion, curves in doc['oracle'].items():
        for v, curve in curves.items():
            assert len(curve) == len(gd.DEGRADATIONS), (criterion, v)
    for criterion, rows in doc['msnn_vs_labels'].items():
        assert rows and all(1 <= r['type'] <= 4 and r['n'] > 0 for r in rows)
        assert all(0.0 < r['predicted_s'] <= 2.0 for r in rows)


def test_a_rerun_is_answered_from_the_cache(quick):
    cfg, cache, doc, _ = quick
    again = Runner(workers=1, cache=cache)
    doc2 = gd.run(cfg, again)
    assert again.trials_run == 0
    assert doc2['chain'] == doc['chain'] and doc2['oracle'] == doc['oracle']


def test_files_and_bad_input(quick, tmp_path):
    cfg, _, doc, _ = quick
    paths = gd.write_extra(tmp_path, doc)
    assert all(p.stat().st_size > 0 for p in paths)
    text = (tmp_path / 'gap-decomposition.md').read_text()
    assert '## The chain' in text and '## Ceiling' in text
    assert cli_main.main(['experiment', 'gap-decomposition', '--quick', '--handover-cost',
                          '--out', str(tmp_path), '--no-cache', '--quiet']) == 2
    json.dumps(doc)  # JSON-safe
    assert dataclasses.asdict(cfg)['trials'] == 4


def test_curve_and_hull_reads():
    curve = [{'interval_ms': 100.0, 'gap_atcnn_pct': 2.0},
             {'interval_ms': 300.0, 'gap_atcnn_pct': 6.0}]
    assert gd.read_curve(curve, 200.0) == pytest.approx(4.0)
    assert gd.read_curve(curve, 50.0) is None  # no extrapolation
    points = [(10.0, 0.0), (100.0, 5.0), (1000.0, 10.0), (2000.0, 40.0)]
    assert gd.hull_read(points, 100.0) == pytest.approx(10.0 * 90 / 990)  # (100, 5) is above
    assert gd.hull_read(points, 1500.0) == pytest.approx(25.0)
    assert gd.hull_read(points, 5.0) is None
