"""ATCNN training on a tiny synthetic dataset: the loss falls, export and logs are right."""

import csv

import numpy as np
import pytest

torch = pytest.importorskip('torch')

from hlwnet_ros.learning.atcnn_dataset import Snapshots, concat  # noqa: E402
from hlwnet_ros.learning.atcnn_inference import AtcnnModel  # noqa: E402
from hlwnet_ros.learning.atcnn_torch import (SampleSet, TrainConfig, split_snapshots,  # noqa
                                             torch_probabilities, train)
from hlwnet_ros.learning.mirror import mirror_input  # noqa: E402

FAST = dict(epochs=4, batch_size=64, lr=2e-3, patience=10, threads=1)


def synthetic(n_snapshots=60, seed=0) -> Snapshots:
    """Snapshots labelled by the strongest AP (a rule the network can learn quickly)."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(n_snapshots):
        n = int(rng.integers(2, 12))
        sinr = rng.uniform(-20, 60, (n, 17))
        parts.append((sinr, rng.uniform(10, 500, n), sinr.argmax(axis=1)))
    return concat(parts, meta={'scenario_hash': 'test', 'scenario_name': 'ji2024', 'seed': seed,
                               'ues_min': 2, 'ues_max': 11, 'gt_candidates': 17})


def test_training_lowers_the_loss():
    result = train(synthetic(200), TrainConfig(**FAST, val_fraction=0.25), progress=False)
    history = result['history']
    assert len(history) == FAST['epochs']
    assert history[-1]['train_loss'] < history[0]['train_loss'] - 0.2
    assert history[-1]['val_loss'] < history[0]['val_loss']
    assert result['metrics']['val_accuracy'] > 1 / 17


@pytest.mark.parametrize('seed', [0, 1])
def test_training_is_deterministic_by_seed(seed):
    snaps = synthetic(20)
    cfg = TrainConfig(**{**FAST, 'epochs': 1, 'seed': seed})
    first = train(snaps, cfg, progress=False)['arrays']
    second = train(snaps, cfg, progress=False)['arrays']
    for key in first:
        np.testing.assert_array_equal(first[key], second[key])


def test_samples_mirror_each_target_and_split_by_snapshot():
    snaps = synthetic(10)
    train_ids, val_ids = split_snapshots(10, 0.3, seed=0)
    assert len(val_ids) == 3 and not set(train_ids) & set(val_ids)
    samples = SampleSet(snaps, val_ids)
    assert len(samples) == snaps.n_ues[val_ids].sum()
    x, y = samples.batch(np.arange(len(samples)))
    s = val_ids[0]
    rows = slice(snaps.offsets[s], snaps.offsets[s] + snaps.n_ues[s])
    for t in range(snaps.n_ues[s]):
        np.testing.assert_array_equal(x[t].numpy(),
                                      mirror_input(snaps.sinr_db[rows], snaps.rates_mbps[rows], t))
        assert int(y[t]) == snaps.labels[rows][t]


def test_exported_model_matches_torch_and_run_training_writes_logs(tmp_path):
    from hlwnet_ros.learning.atcnn_dataset import SETTINGS_FILE
    from hlwnet_ros.learning.train_atcnn import run_training
    snaps = synthetic(30)
    # a minimal on-disk dataset: one shard holding every snapshot
    data = tmp_path / 'data'
    data.mkdir()
    np.savez(data / 'shard_00000.npz', sinr_db=snaps.sinr_db, rates_mbps=snaps.rates_mbps,
             labels=snaps.labels, n_ues=snaps.n_ues.astype(np.int16))
    import json
    (data / SETTINGS_FILE).write_text(json.dumps({**snaps.meta, 'snapshots': 30,
                                                  'shard_size': 30}))
    out = tmp_path / 'model.npz'
    meta = run_training(data, out, TrainConfig(**{**FAST, 'epochs': 2}), progress=False,
                        command='hlwnet train atcnn --data DIR')
    assert meta['dataset']['samples'] == snaps.n_samples and meta['scenario_hash'] == 'test'
    assert meta['training']['epochs_run'] == 2 and 'val_accuracy' in meta['metrics']
    with open(tmp_path / 'model_train.csv', encoding='utf-8') as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r['epoch']) for r in rows] == [1, 2]
    assert (tmp_path / 'model_train.png').stat().st_size > 1000
    card = (tmp_path / 'model.md').read_text()
    assert 'hlwnet train atcnn --data DIR' in card and f"{snaps.n_samples} target samples" in card
    from hlwnet_ros.learning.model_files import load_model
    arrays, _ = load_model(out, 'atcnn')
    model = AtcnnModel.load(out)
    sinr, rates = snaps.sinr_db[:7], snaps.rates_mbps[:7]
    x = np.stack([mirror_input(sinr, rates, t) for t in range(7)])
    np.testing.assert_allclose(model.probabilities_all(sinr, rates),
                               torch_probabilities(arrays, x), atol=1e-5)


def test_bad_hyper_parameters_name_the_flag():
    from hlwnet_ros.errors import ConfigError
    from hlwnet_ros.learning.train_atcnn import check_config
    with pytest.raises(ConfigError, match='--lr'):
        check_config(TrainConfig(lr=0.0))
    with pytest.raises(ConfigError, match='--val-fraction'):
        check_config(TrainConfig(val_fraction=1.0))


def test_card_evaluation_section_is_replaced(tmp_path):
    from hlwnet_ros.learning import atcnn_card
    row = {'agreement': 0.7, 'gt_self_agreement': 0.75, 'throughput_ratio': 0.95,
           'sss_throughput_ratio': 0.3}
    result = {**row, 'snapshots': 3, 'samples': 90, 'seed': 4, 'per_ues': {'10-19': row},
              'done': {'agreement_needed': 0.65, 'agreement_ok': True,
                       'throughput_ratio_ok': True}}
    card = tmp_path / 'm.md'
    card.write_text(f'# card\n\n{atcnn_card.EVAL_START}\nold\n{atcnn_card.EVAL_END}\ntail\n')
    atcnn_card.update_evaluation(card, result, 'hlwnet evaluate atcnn')
    atcnn_card.update_evaluation(card, {**result, 'seed': 5}, 'hlwnet evaluate atcnn')
    text = card.read_text()
    assert 'old' not in text and text.count(atcnn_card.EVAL_START) == 1
    assert 'seed 5' in text and '| 10-19 | 0.7000 |' in text and text.endswith('tail\n')
