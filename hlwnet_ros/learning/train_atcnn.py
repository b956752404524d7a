"""``hlwnet train atcnn``: train on a dataset folder, log the curves, export the ``.npz``.

Writes the model file (weights, normalisation constants, metadata), a per-epoch CSV of
train/validation loss and accuracy, and a PNG of the curves beside it.
"""

import csv
import dataclasses
import datetime
import time
from pathlib import Path

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning import atcnn_card, mirror, model_files
from hlwnet_ros.learning.atcnn_dataset import load_dataset
from hlwnet_ros.learning.atcnn_torch import TrainConfig, train

CSV_FIELDS = ('epoch', 'train_loss', 'train_accuracy', 'val_loss', 'val_accuracy', 'seconds')


def check_config(cfg: TrainConfig) -> None:
    """Raise :class:`ConfigError` naming the flag of an out-of-range hyper-parameter."""
    checks = [('--epochs', cfg.epochs >= 1, '>= 1'), ('--batch-size', cfg.batch_size >= 2, '>= 2'),
              ('--lr', cfg.lr > 0, '> 0'), ('--weight-decay', cfg.weight_decay >= 0, '>= 0'),
              ('--val-fraction', 0 <= cfg.val_fraction < 1, 'in [0, 1)'),
              ('--patience', cfg.patience >= 1, '>= 1'), ('--threads', cfg.threads >= 1, '>= 1')]
    for flag, ok, allowed in checks:
        if not ok:
            raise ConfigError(f'{flag} must be {allowed}')


def run_training(data_dir, out_path, cfg: TrainConfig, log_prefix=None, limit=None,
                 progress: bool = True, command: str = None) -> dict:
    """Train an ATCNN on ``data_dir`` and write ``out_path`` (+ ``.csv``/``.png`` logs).

    Args:
        data_dir: a complete dataset folder (``hlwnet dataset atcnn``).
        out_path: the model ``.npz`` to write.
        cfg: hyper-parameters.
        log_prefix: path prefix of the CSV/PNG logs (default: ``out_path`` without suffix,
            plus ``_train``).
        limit: use only the first ``limit`` snapshots.
        progress: tqdm bars.
        command: the command line for the model card (default: none written).

    Returns:
        The model metadata written.
    """
    check_config(cfg)
    snaps = load_dataset(data_dir, limit)
    out_path = Path(out_path)
    prefix = Path(log_prefix) if log_prefix else out_path.with_name(out_path.stem + '_train')
    prefix.parent.mkdir(parents=True, exist_ok=True)
    csv_path = prefix.with_suffix('.csv')
    t0 = time.perf_counter()
    with open(csv_path, 'w', newline='', encoding='utf-8') as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        writer.writeheader()

        def log(row):
            writer.writerow(row)
            fh.flush()
            if progress:
                print(f'epoch {row["epoch"]:3d}  train loss {row["train_loss"]:.4f} '
                      f'acc {row["train_accuracy"]:.4f}  val loss {row["val_loss"]:.4f} '
                      f'acc {row["val_accuracy"]:.4f}  ({row["seconds"]:.0f} s)', flush=True)

        def save(result):
            meta = model_metadata(snaps, cfg, result, data_dir, time.perf_counter() - t0)
            model_files.save_model(out_path, result['arrays'], meta)
            if command:
                atcnn_card.card_path(out_path).write_text(atcnn_card.training_card(
                    meta, command, out_path.stat().st_size), encoding='utf-8')
            return meta

        result = train(snaps, cfg, log=log, progress=progress, on_best=save)
    meta = save(result)
    plot_curves(result['history'], prefix.with_suffix('.png'))
    return meta


def model_metadata(snaps, cfg, result, data_dir, seconds) -> dict:
    """The ``__meta__`` of an exported ATCNN."""
    m = snaps.meta
    return {
        'kind': 'atcnn', 'scenario_hash': m['scenario_hash'],
        'scenario_name': m['scenario_name'],
        'n_slots': mirror.N_SLOTS, 'n_aps': int(snaps.sinr_db.shape[1]),
        'normalisation': {'snr_min_db': mirror.SNR_MIN_DB, 'snr_max_db': mirror.SNR_MAX_DB,
                          'rate_max_mbps': mirror.RATE_MAX_MBPS},
        'dataset': {'dir': str(data_dir), 'seed': m['seed'], 'snapshots': len(snaps.n_ues),
                    'samples': snaps.n_samples, 'ues_min': m['ues_min'],
                    'ues_max': m['ues_max'], 'gt_candidates': m.get('gt_candidates')},
        'training': {**dataclasses.asdict(cfg), 'best_epoch': result['best_epoch'],
                     'epochs_run': len(result['history']),
                     'train_samples': result['train_samples'],
                     'val_samples': result['val_samples'], 'seconds': round(seconds, 1)},
        'metrics': result['metrics'],
        'git_commit': model_files.git_commit(),
        'created_utc': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
    }


def plot_curves(history, png_path) -> None:
    """Loss and accuracy per epoch, train and validation, as a PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    epochs = [r['epoch'] for r in history]
    fig, (ax_loss, ax_acc) = plt.subplots(1, 2, figsize=(9, 3.5))
    for split in ('train', 'val'):
        ax_loss.plot(epochs, [r[f'{split}_loss'] for r in history], label=split)
        ax_acc.plot(epochs, [r[f'{split}_accuracy'] for r in history], label=split)
    ax_loss.set(xlabel='epoch', ylabel='cross-entropy', title='ATCNN loss')
    ax_acc.set(xlabel='epoch', ylabel='accuracy (GT host)', title='ATCNN accuracy')
    for ax in (ax_loss, ax_acc):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    plt.close(fig)
