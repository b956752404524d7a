"""``hlwnet train msnn --data DIR``: train and export the MSNNs of one label criterion.

One run trains, from one label dataset (:mod:`msnn_dataset`), every model of its criterion:

* ``type1..type4``: one MSNN per AP type (the paper's AP classification);
* ``mixed``: one MSNN on the samples of every type, without AP classification (Fig. 6);
* ``no-sinr`` / ``no-theta`` / ``no-speed`` x type: per-type MSNNs with one input removed
  (the input ablation, Fig. 8).

Training follows the authors' final runs (MODEL.md §8.1) but shorter (100 epochs; the
paper's curves settle after ~50): MSE on label / 2 s against the sigmoid output, Adam
(lr 5e-4), batch 100, an 80/20 train/validation split, BatchNorm after
every linear layer (``--no-batchnorm`` for the paper's plain network). The split is by UE
track (trace, UE), not by sample: one UE's samples of a trace come from overlapping windows,
so a random split would leak near-copies into the validation set. SINR is min-max
normalised on the training set; theta by pi and speed by 10 m/s as in the authors' inference
code. Each model is
written as ``msnn_<criterion>[_<ablation>]_<type1..4|mixed>.npz`` with its training
metrics in the metadata, and a model card ``msnn_<criterion>.md`` lists them all.
"""

import math
import os
import sys
from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning.msnn_dataset import fork_pool
from hlwnet_ros.learning.msnn_features import FEATURES
from hlwnet_ros.learning.msnn_inference import AP_TYPES, KIND, MIXED_TYPE, model_name

#: Input ablations: name -> the feature removed.
ABLATIONS = {'no-sinr': 'sinr_db', 'no-theta': 'theta_rad', 'no-speed': 'speed_mps'}
#: Output scale and clip of the interval, seconds.
SCALE_S, MIN_S, MAX_S = 2.0, 0.01, 2.0
#: Fixed normalisation ranges of theta (rad) and speed (m/s); SINR uses the training set.
FIXED_RANGES = {'theta_rad': (0.0, math.pi), 'speed_mps': (0.0, 10.0)}
#: Which groups of models ``--what`` selects.
GROUPS = ('per-type', 'mixed', 'ablations')


def model_jobs(what: str) -> list:
    """``[(ap_type, ablation or None), ...]`` for ``--what`` (``all`` or one of GROUPS)."""
    jobs = []
    if what in ('all', 'per-type'):
        jobs += [(t, None) for t in AP_TYPES]
    if what in ('all', 'mixed'):
        jobs.append((MIXED_TYPE, None))
    if what in ('all', 'ablations'):
        jobs += [(t, a) for a in ABLATIONS for t in AP_TYPES]
    return jobs


def split_by_group(groups: np.ndarray, val_fraction: float, seed: int) -> np.ndarray:
    """Boolean mask of validation rows: a seeded random ``val_fraction`` of the groups."""
    unique = np.unique(groups)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    n_val = max(1, int(round(val_fraction * len(unique)))) if len(unique) > 1 else 0
    return np.isin(groups, rng.permutation(unique)[:n_val])


def ue_track_groups(data: dict) -> np.ndarray:
    """One group id per (trace, UE): the samples of one UE's track share overlapping windows."""
    return np.asarray(data['trace'], dtype=np.int64) * 1000 + np.asarray(data['ue'], np.int64)


def feature_matrix(data: dict, features) -> np.ndarray:
    """(N, F) raw feature matrix of the dataset columns ``features``."""
    return np.column_stack([np.asarray(data[f], dtype=float) for f in features])


def normalisation(x_train: np.ndarray, features) -> tuple:
    """``(min, span)`` per feature: fixed for theta and speed, training-set range for SINR."""
    lo, span = np.empty(len(features)), np.empty(len(features))
    for i, name in enumerate(features):
        if name in FIXED_RANGES:
            a, b = FIXED_RANGES[name]
        else:
            a, b = float(x_train[:, i].min()), float(x_train[:, i].max())
        lo[i], span[i] = a, max(b - a, 1e-6)
    return lo, span


def train_one(x: np.ndarray, y_s: np.ndarray, val: np.ndarray, features, *, epochs: int,
              lr: float, batch_size: int, batchnorm: bool, seed: int) -> tuple:
    """Train one MSNN; returns ``(folded arrays, metrics dict, loss history)``.

    Args:
        x: (N, F) raw features.
        y_s: (N,) labels, seconds.
        val: (N,) validation mask.
        features: names of the F columns.
        epochs: passes over the training rows.
        lr: Adam learning rate.
        batch_size: rows per step.
        batchnorm: BatchNorm after every linear layer (the authors' code).
        seed: torch seed (initial weights, batch order).
    """
    import torch
    from hlwnet_ros.learning.msnn_torch import MsnnTorch, fold_arrays
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    lo, span = normalisation(x[~val], features)
    xn = torch.as_tensor((x - lo) / span, dtype=torch.float32)
    yn = torch.as_tensor(y_s / SCALE_S, dtype=torch.float32)
    train_idx = torch.as_tensor(np.flatnonzero(~val))
    val_idx = torch.as_tensor(np.flatnonzero(val))
    model = MsnnTorch(len(features), batchnorm=batchnorm)
    model.init_output_bias(float(yn[train_idx].mean()))
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    loss_fn = torch.nn.MSELoss()
    history = []
    for _ in range(epochs):
        model.train()
        order = train_idx[torch.randperm(len(train_idx), generator=gen)]
        for start in range(0, len(order), batch_size):
            batch = order[start:start + batch_size]
            if len(batch) < 2 and batchnorm:
                continue  # BatchNorm needs two samples
            opt.zero_grad()
            loss = loss_fn(model(xn[batch]), yn[batch])
            loss.backward()
            opt.step()
        history.append(_losses(model, xn, yn, train_idx, val_idx))
    arrays = fold_arrays(model, lo, span)
    train_loss, val_loss = history[-1]
    pred = _predict_seconds(model, xn)
    metrics = {'train_loss': train_loss, 'val_loss': val_loss,
               'val_over_train_loss': val_loss / train_loss if train_loss > 0 else float('nan'),
               'train_mae_s': float(np.mean(np.abs(pred[~val] - y_s[~val]))),
               'val_mae_s': float(np.mean(np.abs(pred[val] - y_s[val]))) if val.any() else None,
               'n_train': int((~val).sum()), 'n_val': int(val.sum()),
               'input_min': lo.tolist(), 'input_span': span.tolist()}
    return arrays, metrics, history


def _losses(model, xn, yn, train_idx, val_idx) -> tuple:
    import torch
    model.eval()
    with torch.no_grad():
        out = model(xn)
        train = float(torch.mean((out[train_idx] - yn[train_idx]) ** 2))
        val = float(torch.mean((out[val_idx] - yn[val_idx]) ** 2)) if len(val_idx) else math.nan
    return train, val


def _predict_seconds(model, xn) -> np.ndarray:
    import torch
    model.eval()
    with torch.no_grad():
        return np.clip(SCALE_S * model(xn).double().numpy(), MIN_S, MAX_S)


def train_all(data: dict, data_meta: dict, out_dir, *, what: str = 'all', epochs: int = 100,
              lr: float = 5e-4, batch_size: int = 100, batchnorm: bool = True,
              val_fraction: float = 0.2, seed: int = 0, progress: bool = True,
              workers: int = 1, command: str = '') -> list:
    """Train every model of ``what`` on one dataset and write them to ``out_dir``.

    Model k of the job list uses torch seed ``seed + k`` whatever ``workers`` is, so the
    files do not depend on the parallelism.

    Returns:
        ``[(file name, meta dict), ...]`` of the written models.
    """
    from tqdm import tqdm
    from hlwnet_ros.learning.model_files import git_commit, save_model
    criterion = data_meta['criterion']
    val = split_by_group(ue_track_groups(data), val_fraction, seed)
    settings = dict(epochs=epochs, lr=lr, batch_size=batch_size, batchnorm=batchnorm)
    jobs = []
    for k, (ap_type, ablation) in enumerate(model_jobs(what)):
        rows = np.ones(len(data['ap_type']), bool) if ap_type == MIXED_TYPE \
            else data['ap_type'] == ap_type
        if rows.sum() < 10:
            raise ConfigError(f'--data has only {int(rows.sum())} samples of AP type '
                              f'{ap_type}; need at least 10')
        features = tuple(f for f in FEATURES if f != ABLATIONS.get(ablation))
        jobs.append((feature_matrix(data, features)[rows], data['label_s'][rows].astype(float),
                     val[rows], features, dict(settings, seed=seed + k)))
    common = {'kind': KIND, 'scenario_hash': data_meta['scenario_hash'],
              'scenario_name': data_meta['scenario_name'], 'criterion': criterion,
              'output_scale_s': SCALE_S, 'min_interval_s': MIN_S, 'max_interval_s': MAX_S,
              'batchnorm_folded': batchnorm, 'epochs': epochs, 'lr': lr,
              'batch_size': batch_size, 'val_fraction': val_fraction, 'train_seed': seed,
              'data_seed': data_meta['seed'], 'data_shard_key': data_meta['shard_key'],
              'atcnn_sha256': data_meta['atcnn_sha256'], 'git_commit': git_commit(),
              'data_command': data_meta.get('command'),
              'data_per_type': data_meta.get('per_type'),
              'label_stats': data_meta.get('label_stats'), 'command': command}
    written = []
    bar = tqdm(total=len(jobs), desc=f'train msnn ({criterion})', unit='model',
               disable=not progress, file=sys.stderr)
    with fork_pool(workers) as pool:
        for (ap_type, ablation), job, (arrays, metrics) in zip(
                model_jobs(what), jobs, pool.imap(_train_job, jobs)):
            meta = dict(common, ap_type=ap_type, ablation=ablation, features=list(job[3]),
                        seed=job[4]['seed'], metrics=metrics)
            name = model_name(criterion, ap_type, ablation) + '.npz'
            save_model(Path(out_dir) / name, arrays, meta)
            written.append((name, meta))
            bar.update()
    bar.close()
    return written


def _train_job(job) -> tuple:
    import torch
    torch.set_num_threads(1)  # tiny networks: more threads only add overhead (and noise)
    x, y, val, features, settings = job
    arrays, metrics, _ = train_one(x, y, val, features, **settings)
    return arrays, metrics


def add_train_arguments(parser) -> None:
    """Flags of ``hlwnet train msnn``."""
    from hlwnet_ros.learning.model_files import MODELS_DIR
    parser.add_argument('--data', required=True, metavar='DIR',
                        help='label dataset from `hlwnet dataset msnn`')
    parser.add_argument('--out', default=str(MODELS_DIR), metavar='DIR',
                        help='where to write the .npz models and the card (default: the '
                             'shipped models folder)')
    parser.add_argument('--what', choices=('all',) + GROUPS, default='all',
                        help='per-type models, the mixed model, the input ablations, or all')
    parser.add_argument('--epochs', type=int, default=100, help='epochs (default 100)')
    parser.add_argument('--lr', type=float, default=5e-4, help='Adam learning rate (5e-4)')
    parser.add_argument('--batch-size', type=int, default=100, help='batch size (100)')
    parser.add_argument('--no-batchnorm', action='store_true',
                        help="the paper's network without BatchNorm (the authors' code has it)")
    parser.add_argument('--val-fraction', type=float, default=0.2,
                        help='fraction of UE tracks (trace, UE) held out for validation (0.2)')
    parser.add_argument('--seed', type=int, default=0, help='training seed (default 0)')
    parser.add_argument('--workers', type=int, default=min(2, os.cpu_count() or 1),
                        help='models trained in parallel (default: min(2, CPUs))')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def run_train(args) -> int:
    """Handler of ``hlwnet train msnn``."""
    from hlwnet_ros.learning.msnn_dataset import cli_command, load_labels
    from hlwnet_ros.learning.msnn_evaluation import write_card
    _check_flags(args)
    data, data_meta = load_labels(args.data)
    command = cli_command()
    written = train_all(data, data_meta, args.out, what=args.what, epochs=args.epochs,
                        lr=args.lr, batch_size=args.batch_size,
                        batchnorm=not args.no_batchnorm, val_fraction=args.val_fraction,
                        seed=args.seed, progress=not args.no_progress,
                        workers=args.workers, command=command)
    card = write_card(args.out, data_meta['criterion'])
    for name, meta in written:
        m = meta['metrics']
        print(f'{name:<34} val MAE {m["val_mae_s"]:.3f} s  val/train loss '
              f'{m["val_over_train_loss"]:.2f}')
    print(f'wrote {len(written)} models to {args.out}; card {card}')
    return 0


def _check_flags(args) -> None:
    checks = [(args.epochs >= 1, '--epochs', '>= 1'), (args.lr > 0, '--lr', '> 0'),
              (args.batch_size >= 2, '--batch-size', '>= 2'),
              (0.0 < args.val_fraction < 1.0, '--val-fraction', '(0, 1)'),
              (args.workers >= 1, '--workers', '>= 1')]
    for ok, flag, allowed in checks:
        if not ok:
            raise ConfigError(f'{flag} = {getattr(args, flag[2:].replace("-", "_"))!r} is '
                              f'out of range; allowed: {allowed}')
    if not os.path.isdir(args.data):
        raise ConfigError(f'--data {args.data}: no such folder')
