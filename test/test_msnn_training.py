"""MSNN training, export, evaluation and label datasets (small, synthetic, fast)."""

import argparse
import json
import math

import numpy as np
import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning import msnn_dataset, msnn_evaluation, train_msnn
from hlwnet_ros.learning.msnn_features import FEATURES
from hlwnet_ros.learning.msnn_inference import MsnnModel, MsnnSet
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']


@pytest.fixture
def torch_one_thread():
    """Skip without torch (``make test TRAIN_DEPS=``); one thread on the shared cores."""
    torch = pytest.importorskip('torch')
    torch.set_num_threads(1)
    return torch


def _synthetic(n_per_type=150, seed=0):
    """A label set whose interval falls with speed and depends on the type."""
    rng = np.random.default_rng(seed)
    n = 4 * n_per_type
    data = {name: np.zeros(n) for name in msnn_dataset.COLUMNS}
    data['ap_type'] = np.repeat([1, 2, 3, 4], n_per_type)
    data['sinr_db'] = rng.uniform(0, 40, n)
    data['theta_rad'] = rng.uniform(0, math.pi, n)
    data['speed_mps'] = rng.uniform(0, 10, n)
    data['trace'] = rng.integers(0, 30, n)
    data['ue'] = rng.integers(0, 50, n)
    shape = 0.6 + 0.2 * data['ap_type'] / 4 + 0.2 * np.cos(data['theta_rad'])
    label = 1.8 / (1 + data['speed_mps']) * shape
    data['label_s'] = np.clip(label + rng.normal(0, 0.05, n), 0.01, 2.0)
    meta = {'kind': 'msnn-labels', 'criterion': 'paper', 'seed': seed,
            'scenario_hash': SC.physics_hash(), 'scenario_name': 'ji2024',
            'shard_key': f'synthetic-{seed}', 'atcnn_sha256': 'none', 'per_type': n_per_type}
    return data, meta


def test_training_lowers_the_loss_and_is_deterministic(torch_one_thread):
    data, _ = _synthetic()
    x = train_msnn.feature_matrix(data, FEATURES)
    val = train_msnn.split_by_group(train_msnn.ue_track_groups(data), 0.2, 0)
    kwargs = dict(epochs=15, lr=5e-3, batch_size=50, batchnorm=True, seed=3)
    arrays, metrics, history = train_msnn.train_one(x, data['label_s'], val, FEATURES,
                                                    **kwargs)
    assert history[-1][0] < 0.5 * history[0][0]
    assert metrics['val_mae_s'] < 0.25
    again, _, _ = train_msnn.train_one(x, data['label_s'], val, FEATURES, **kwargs)
    for name in arrays:
        np.testing.assert_array_equal(arrays[name], again[name])
    # The exported arrays reproduce the torch model's validation error.
    pred = MsnnModel(arrays, {'features': FEATURES}).predict(x[val])
    assert np.mean(np.abs(pred - data['label_s'][val])) == pytest.approx(
        metrics['val_mae_s'], abs=1e-5)


def test_split_keeps_each_ue_track_on_one_side():
    data = {'trace': np.repeat(np.arange(4), 10), 'ue': np.tile(np.arange(5), 8)}
    groups = train_msnn.ue_track_groups(data)
    assert len(np.unique(groups)) == 20
    val = train_msnn.split_by_group(groups, 0.3, 1)
    assert set(groups[val]).isdisjoint(groups[~val])
    assert len(set(groups[val])) == 6


def test_model_jobs_cover_types_mixed_and_ablations():
    jobs = train_msnn.model_jobs('all')
    assert len(jobs) == 4 + 1 + 12
    assert (0, None) in jobs and (3, 'no-speed') in jobs
    assert train_msnn.model_jobs('per-type') == [(t, None) for t in (1, 2, 3, 4)]


def _train_args(data_dir, out_dir, **extra):
    parser = argparse.ArgumentParser()
    train_msnn.add_train_arguments(parser)
    argv = ['--data', str(data_dir), '--out', str(out_dir), '--epochs', '4', '--no-progress']
    for key, value in extra.items():
        argv += [f'--{key.replace("_", "-")}', str(value)]
    return parser.parse_args(argv)


def test_train_evaluate_and_card_end_to_end(tmp_path, capsys, torch_one_thread):
    data, meta = _synthetic()
    msnn_dataset.save_labels(tmp_path / 'train', data, meta)
    test_data, test_meta = _synthetic(60, seed=9)
    msnn_dataset.save_labels(tmp_path / 'test', test_data, test_meta)
    models = tmp_path / 'models'
    assert train_msnn.run_train(_train_args(tmp_path / 'train', models, lr=0.005,
                                            workers=2)) == 0
    assert len(list(models.glob('msnn_paper_*.npz'))) == 17
    MsnnSet.load('paper', models, SC)  # a complete, consistent per-type set
    # One worker gives the same files as two (per-model seeds).
    serial = tmp_path / 'serial'
    train_msnn.run_train(_train_args(tmp_path / 'train', serial, lr=0.005, workers=1,
                                     what='per-type'))
    for t in (1, 2, 3, 4):
        a = MsnnModel.load(models / f'msnn_paper_type{t}.npz')
        b = MsnnModel.load(serial / f'msnn_paper_type{t}.npz')
        np.testing.assert_array_equal(a.w1, b.w1)

    parser = argparse.ArgumentParser()
    msnn_evaluation.add_evaluate_arguments(parser)
    out = tmp_path / 'eval.json'
    args = parser.parse_args(['--data', str(tmp_path / 'test'), '--json', str(out),
                              '--models', str(models), '--card'])
    assert msnn_evaluation.run_evaluate(args) == 0
    ev = json.loads(out.read_text())
    assert set(ev['per_type']) == {'I', 'II', 'III', 'IV', 'all'}
    assert set(ev['ablations']) == {'full', 'no-sinr', 'no-theta', 'no-speed'}
    entry = ev['per_type']['II']
    assert entry['n'] == 60 and len(entry['ci80_ms']) == 2
    assert entry['ci80_ms'][0] <= entry['ci80_ms'][1]
    assert entry['error_variance_s2'] >= 0.0 and entry['val_over_train_loss'] > 0.0
    assert ev['held_out'] is True
    assert isinstance(ev['checks']['val_within_20pct'], bool)
    card = (models / 'msnn_paper.md').read_text()
    assert '| msnn_paper_type3.npz |' in card and 'Held-out evaluation' in card
    assert '| per-type | I |' in capsys.readouterr().out


def test_error_metrics_known_values():
    m = msnn_evaluation.error_metrics(np.array([-0.2, 0.0, 0.2, 0.4]), ratio=1.1)
    assert m['mae_s'] == pytest.approx(0.2)
    assert m['mean_error_s'] == pytest.approx(0.1)
    assert m['error_variance_s2'] == pytest.approx(0.05)
    assert m['ci80_ms'] == pytest.approx([-140.0, 340.0])


def test_bad_training_flags_raise_config_error(tmp_path, torch_one_thread):
    data, meta = _synthetic(20)
    msnn_dataset.save_labels(tmp_path, data, meta)
    with pytest.raises(ConfigError, match='--epochs'):
        train_msnn.run_train(_train_args(tmp_path, tmp_path / 'm', epochs=0))
    with pytest.raises(ConfigError, match='--data'):
        train_msnn.run_train(_train_args(tmp_path / 'nowhere', tmp_path / 'm'))


def test_load_labels_rejects_other_folders(tmp_path):
    with pytest.raises(ConfigError, match='--data'):
        msnn_dataset.load_labels(tmp_path)


# --- label datasets with a hand-made host decider ----------------------------------------
def _decider(sinr_db, rates):
    """Even UEs on their best LiFi AP, odd UEs on WiFi: every AP type occurs."""
    hosts = np.argmax(sinr_db[:, :SC.n_lifi], axis=1)
    hosts[1::2] = SC.wifi_index
    return hosts


@pytest.mark.parametrize('criterion', ['paper', 'ji2024'])
def test_dataset_is_deterministic_and_balanced(tmp_path, criterion):
    cfg = msnn_dataset.MsnnDatasetConfig(scenario=SC, criterion=criterion, per_type=15,
                                         seed=4, n_ues=12, trace_s=1.0, t0_spacing_s=0.5)
    one = msnn_dataset.generate(cfg, tmp_path / 'a', workers=1, progress=False,
                                decide_all=_decider)
    two = msnn_dataset.generate(cfg, tmp_path / 'b', workers=2, progress=False,
                                decide_all=_decider)
    a, _ = msnn_dataset.load_labels(tmp_path / 'a')
    b, _ = msnn_dataset.load_labels(tmp_path / 'b')
    for name in msnn_dataset.COLUMNS:
        np.testing.assert_array_equal(a[name], b[name])
    assert np.bincount(a['ap_type'], minlength=5)[1:].tolist() == [15] * 4
    assert np.all((a['label_s'] >= 0.01) & (a['label_s'] <= 2.0))
    assert np.all((a['theta_rad'] >= 0) & (a['theta_rad'] <= math.pi))
    assert np.all((a['speed_mps'] > 0) & (a['speed_mps'] <= 10.0 + 1e-9))
    assert one['traces_used'] == two['traces_used'] and one['criterion'] == criterion
    other = msnn_dataset.generate(cfg.__class__(**{**cfg.__dict__, 'seed': 5}),
                                  tmp_path / 'c', progress=False, decide_all=_decider)
    c, _ = msnn_dataset.load_labels(tmp_path / 'c')
    assert not np.array_equal(a['sinr_db'], c['sinr_db'])
    assert other['seed'] == 5


def test_dataset_flags_are_validated():
    bad = msnn_dataset.MsnnDatasetConfig(scenario=SC, per_type=0)
    with pytest.raises(ConfigError, match='--per-type'):
        bad.validate()
    with pytest.raises(ConfigError, match='--criterion'):
        msnn_dataset.MsnnDatasetConfig(scenario=SC, criterion='magic').validate()
    with pytest.raises(ConfigError, match='--ues'):
        msnn_dataset.MsnnDatasetConfig(scenario=SC, n_ues=1).validate()


def _rate_decider(sinr_db, rates):
    """Odd UEs on WiFi; even UEs on WiFi only when they need under 40 Mbps."""
    hosts = np.argmax(sinr_db[:, :SC.n_lifi], axis=1)
    hosts[1::2] = SC.wifi_index
    even = np.arange(len(rates)) % 2 == 0
    hosts[even & (np.asarray(rates) < 40.0)] = SC.wifi_index
    return hosts


def test_a_target_rate_is_the_labelled_ues_own_requirement(tmp_path):
    """--target-rate 50 (the authors' final set): each UE is labelled as if it needed 50 Mbps.

    The host decision at t0 is taken per target with its requirement replaced, so an even UE
    that drew under 40 Mbps (WiFi by this decider) is labelled on its LiFi AP instead; the
    same trace (same seed) without a target rate keeps it on WiFi.
    """
    from hlwnet_ros.learning.msnn_traces import TraceContext, label_trace
    common = dict(scenario=SC, criterion='ji2024', per_type=6, seed=4, n_ues=12,
                  trace_s=1.0, t0_spacing_s=0.5)
    drawn = msnn_dataset.MsnnDatasetConfig(**common)
    fixed = msnn_dataset.MsnnDatasetConfig(**common, target_rate_mbps=50.0)
    a = label_trace(drawn, 0, TraceContext(drawn, _rate_decider))
    b = label_trace(fixed, 0, TraceContext(fixed, _rate_decider))
    np.testing.assert_array_equal(a['ue'], b['ue'])  # the same rows: (t0, UE)
    low_even = (a["ue"] % 2 == 0) & (a["rate_mbps"] < 40.0)
    assert low_even.any()  # this seed draws some (checked, so the test can fail)
    assert np.all(a['ap_type'][low_even] == 4) and not np.any(b['ap_type'][low_even] == 4)
    assert np.all(b['rate_mbps'] == 50.0) and np.all(b['thr_t0_mbps'] <= 50.0 + 1e-9)
    high = a["rate_mbps"] >= 40.0  # unaffected UEs: the same host, the same label
    np.testing.assert_array_equal(a['host'][high], b['host'][high])
    assert np.all((b['label_s'] >= 0.01) & (b['label_s'] <= 2.0))
    meta = msnn_dataset.generate(fixed, tmp_path / 'fixed', progress=False,
                                 decide_all=_rate_decider)
    assert meta['settings']['target_rate_mbps'] == 50.0


def test_a_target_rate_needs_the_ji2024_criterion_and_a_sane_value():
    with pytest.raises(ConfigError, match='--target-rate is for --criterion ji2024 only'):
        msnn_dataset.MsnnDatasetConfig(scenario=SC, criterion='paper',
                                       target_rate_mbps=50.0).validate()
    with pytest.raises(ConfigError, match='--target-rate'):
        msnn_dataset.MsnnDatasetConfig(scenario=SC, criterion='ji2024',
                                       target_rate_mbps=0.0).validate()
