"""The GT-labelled ATCNN dataset (sharded, resumable, deterministic), evaluation and CLIs."""

import argparse
import json

import numpy as np
import pytest

from hlwnet_ros.errors import ConfigError, HlwnetError
from hlwnet_ros.learning import atcnn_dataset as ds
from hlwnet_ros.scenario import load_scenario

SC = load_scenario('ji2024')
SMALL = dict(snapshots=5, shard_size=2, ues_range=(10, 12), progress=False)


def _arrays(snaps):
    return (snaps.sinr_db, snaps.rates_mbps, snaps.labels, snaps.n_ues)


@pytest.mark.parametrize('seed', [3, 4])
def test_same_seed_same_dataset_and_valid_contents(tmp_path, seed):
    ds.build_dataset(SC, tmp_path / 'a', seed=seed, workers=1, **SMALL)
    ds.build_dataset(SC, tmp_path / 'b', seed=seed, workers=2, **SMALL)  # parallel == serial
    a, b = ds.load_dataset(tmp_path / 'a'), ds.load_dataset(tmp_path / 'b')
    for x, y in zip(_arrays(a), _arrays(b)):
        np.testing.assert_array_equal(x, y)
    assert len(a.n_ues) == 5 and np.all((a.n_ues >= 10) & (a.n_ues <= 12))
    assert a.sinr_db.shape == (a.n_samples, SC.n_aps)
    assert a.labels.min() >= 0 and a.labels.max() < SC.n_aps
    assert a.sinr_db.min() >= SC.sinr_min_db and a.sinr_db.max() <= SC.sinr_max_db
    assert a.meta['scenario_hash'] == SC.physics_hash() and a.meta['gt_candidates'] == 17
    assert len(list((tmp_path / 'a').glob('shard_*.npz'))) == 3


def test_other_seed_other_dataset(tmp_path):
    ds.build_dataset(SC, tmp_path / 'a', seed=1, workers=1, **SMALL)
    ds.build_dataset(SC, tmp_path / 'b', seed=2, workers=1, **SMALL)
    a, b = ds.load_dataset(tmp_path / 'a'), ds.load_dataset(tmp_path / 'b')
    assert a.sinr_db.shape != b.sinr_db.shape or not np.array_equal(a.sinr_db, b.sinr_db)


def test_resume_regenerates_only_missing_or_corrupt_shards(tmp_path):
    out = tmp_path / 'd'
    ds.build_dataset(SC, out, seed=5, workers=1, **SMALL)
    full = ds.load_dataset(out)
    ds.shard_path(out, 1).unlink()
    ds.shard_path(out, 2).write_bytes(b'corrupt')
    with pytest.raises(HlwnetError, match='incomplete'):
        ds.load_dataset(out)
    untouched = ds.shard_path(out, 0).stat().st_mtime_ns
    ds.build_dataset(SC, out, seed=5, workers=1, **SMALL)
    assert ds.shard_path(out, 0).stat().st_mtime_ns == untouched
    for x, y in zip(_arrays(full), _arrays(ds.load_dataset(out))):
        np.testing.assert_array_equal(x, y)


def test_settings_mismatch_and_bad_flags_are_config_errors(tmp_path):
    ds.build_dataset(SC, tmp_path, seed=5, workers=1, **SMALL)
    with pytest.raises(ConfigError, match='seed'):
        ds.build_dataset(SC, tmp_path, seed=6, workers=1, **SMALL)
    with pytest.raises(ConfigError, match='--snapshots'):
        ds.build_dataset(SC, tmp_path / 'x', seed=1, snapshots=0)
    with pytest.raises(ConfigError, match='--ues-min/--ues-max'):
        ds.build_dataset(SC, tmp_path / 'x', seed=1, snapshots=1, ues_range=(1, 10))
    with pytest.raises(ConfigError, match='dataset.json'):
        ds.load_dataset(tmp_path / 'nothing')


def _tiny_model(tmp_path):
    torch = pytest.importorskip('torch')
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    from hlwnet_ros.learning.atcnn_torch import AtcnnNet, export_arrays
    from hlwnet_ros.learning.model_files import save_model
    torch.manual_seed(0)
    path = save_model(tmp_path / 'm.npz', export_arrays(AtcnnNet().eval()),
                      {'kind': 'atcnn', 'scenario_hash': SC.physics_hash()})
    return path, AtcnnModel.load(path, SC)


def test_evaluation_keys_and_bins(tmp_path):
    from hlwnet_ros.learning.atcnn_evaluation import evaluate, ues_bin
    _, model = _tiny_model(tmp_path)
    result = evaluate(SC, model, snapshots=3, seed=0, ues_range=(10, 25), progress=False)
    for key in ('agreement', 'gt_self_agreement', 'throughput_ratio'):
        assert 0.0 <= result[key] <= 1.5
        for row in result['per_ues'].values():
            assert key in row
    assert set(result['per_ues']) <= {'10-19', '20-29'}
    assert result['samples'] == sum(r['samples'] for r in result['per_ues'].values())
    assert [ues_bin(n) for n in (10, 19, 20, 89, 90, 100)] == \
        ['10-19', '10-19', '20-29', '80-89', '90-100', '90-100']
    again = evaluate(SC, model, snapshots=3, seed=0, ues_range=(10, 25), progress=False)
    assert again == result


def _cli(argv):
    from hlwnet_ros.cli import dataset, evaluate, train
    parser = argparse.ArgumentParser(prog='hlwnet')
    sub = parser.add_subparsers()
    for module in (dataset, train, evaluate):
        module.add_parser(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_dataset_train_evaluate_smoke(tmp_path):
    pytest.importorskip('torch')
    data, model = tmp_path / 'data', tmp_path / 'model.npz'
    assert _cli(['dataset', 'atcnn', '--snapshots', '4', '--seed', '1', '--out', str(data),
                 '--ues-min', '10', '--ues-max', '12', '--workers', '1', '--quiet']) == 0
    assert _cli(['train', 'atcnn', '--data', str(data), '--out', str(model), '--epochs', '1',
                 '--batch-size', '16', '--threads', '1', '--quiet']) == 0
    out = tmp_path / 'eval.json'
    assert _cli(['evaluate', 'atcnn', '--model', str(model), '--snapshots', '2',
                 '--ues-min', '10', '--ues-max', '12', '--json', str(out), '--quiet']) == 0
    result = json.loads(out.read_text())
    assert {'agreement', 'gt_self_agreement', 'throughput_ratio', 'per_ues'} <= set(result)
    with pytest.raises(ConfigError, match='--workers'):
        _cli(['dataset', 'atcnn', '--snapshots', '1', '--out', str(data), '--workers', '0'])


def test_cli_parsers_import_nothing_heavy(repo_root):
    import subprocess
    import sys
    code = ('import argparse, sys\n'
            'from hlwnet_ros.cli import dataset, evaluate, train\n'
            'sub = argparse.ArgumentParser().add_subparsers()\n'
            'for m in (dataset, train, evaluate): m.add_parser(sub)\n'
            'heavy = [m for m in ("torch", "numba", "hlwnet_ros.learning.msnn_dataset", '
            '"hlwnet_ros.physics.channel") if m in sys.modules]\n'
            'assert not heavy, heavy\n')
    subprocess.run([sys.executable, '-c', code], check=True, cwd=repo_root)


def test_msnn_subcommand_delegates_its_flags(capsys):
    pytest.importorskip('hlwnet_ros.learning.msnn_dataset')
    assert _cli(['dataset', 'msnn', '--help']) == 0
    assert 'usage: hlwnet dataset msnn' in capsys.readouterr().out
