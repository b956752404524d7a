"""``hlwnet bench``: the row format, the JSON list and bad targets or paths (exit code 2)."""

import json

import pytest

from hlwnet_ros.bench import timing
from hlwnet_ros.cli import main as cli_main

ROW_KEYS = {'name', 'ues', 'median_us', 'min_us', 'max_us'}


def test_measure_times_every_call_after_the_warmup():
    calls = []
    out = timing.measure(lambda: calls.append(1), repeats=7, warmup=2)
    assert len(calls) == 9 and out['repeats'] == 7
    assert 0.0 <= out['min_us'] <= out['median_us'] <= out['max_us']


def test_row_carries_name_ues_timing_and_extras():
    r = timing.row('x', 5, {'median_us': 2.0, 'min_us': 1.0, 'max_us': 3.0}, note='n')
    assert r == {'name': 'x', 'ues': 5, 'median_us': 2.0, 'min_us': 1.0, 'max_us': 3.0,
                 'note': 'n'}


def test_sss_bench_writes_a_json_list_of_rows(tmp_path, capsys):
    out = tmp_path / 'bench.json'
    assert cli_main.main(['bench', 'sss', '--quick', '--json', str(out)]) == 0
    rows = json.loads(out.read_text())
    assert isinstance(rows, list)
    assert {(r['name'], r['ues']) for r in rows} == \
        {(name, n) for name in ('sss', 'sss-ttt') for n in (10, 20, 50, 100)}
    for r in rows:
        assert ROW_KEYS <= set(r)
        assert 0.0 < r['min_us'] <= r['median_us'] <= r['max_us']
    assert 'median_us' in capsys.readouterr().out


@pytest.mark.parametrize('argv, needle', [
    (['bench', 'nothing'], "unknown bench target 'nothing'"),
    (['bench', 'sss', '--json', '/no/such/folder/b.json'], '--json'),
])
def test_bad_bench_arguments_exit_2(argv, needle, capsys):
    assert cli_main.main(argv) == 2
    assert needle in capsys.readouterr().err


def test_atcnn_bench_rows_numpy_and_torch(tmp_path):
    pytest.importorskip('torch')
    out = tmp_path / 'atcnn.json'
    assert cli_main.main(['bench', 'atcnn', '--quick', '--json', str(out)]) == 0
    rows = json.loads(out.read_text())
    assert {(r['name'], r['ues']) for r in rows} == {
        ('atcnn-single', 100), ('atcnn-single', 50), ('atcnn-single-torch', 100),
        ('atcnn-batched', 100), ('atcnn-batched-torch', 100)}
    for r in rows:
        assert r['threads'] == 1 and 0.0 < r['min_us'] <= r['median_us'] <= r['max_us']
    batched = next(r for r in rows if r['name'] == 'atcnn-batched')
    assert batched['total_us'] == pytest.approx(batched['median_us'] * 100)


def test_engine_ms_atcnn_extra_row_on_a_small_run():
    """Fresh ``hlwnet simulate`` processes in pairs; the row gives their differences."""
    from hlwnet_ros.bench.engine import EXTRA_TARGET_US, extra_cost_row
    r = extra_cost_row(pairs=1, ues=4, duration_s=0.2)
    assert ROW_KEYS <= set(r) and r['name'] == 'engine-ms-atcnn-extra' and r['ues'] == 4
    assert r['repeats'] == 1 and r['min_us'] == r['median_us'] == r['max_us']
    assert r['min_us'] == pytest.approx(r['ms_atcnn_process_us'] - r['sss_process_us'])
    assert r['sss_process_us'] > 0.0 and r['target_us'] == EXTRA_TARGET_US
    assert isinstance(r['warm_extra_us'], float)
