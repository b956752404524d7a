"""Train the RNN interval baseline on an MSNN label dataset and export it (MODEL.md §8.4).

``python -m hlwnet_ros.learning.train_rnn --data DIR --out hlwnet_ros/models/rnn_ji2024.npz``

The samples are the MSNN labels of ``DIR`` (``hlwnet dataset msnn``, any criterion) with
the UE's 10-step window as input (:mod:`rnn_dataset`); one model for every AP type. As the
authors (RNN_training.py): MSE on label / 2 s against the sigmoid output, Adam, StepLR
(every 10 epochs x 0.9), batch 100. They ran 301 epochs over 800 sequences; a label set of
thousands of samples per type gives 40x the steps per epoch, so 100 epochs is the default.
The split is 80/20 by trace (as the MSNNs), and the epoch with the lowest validation loss
is exported. SINR is min-max
normalised on the training set, theta by pi and speed by 10 m/s. A model card
``rnn_<scenario>.md`` is written beside the model.
"""

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ConfigError, HlwnetError
from hlwnet_ros.learning.rnn_dataset import FEATURES, WINDOW, build_windows
from hlwnet_ros.learning.rnn_inference import KIND

#: Output scale and clip of the interval, seconds.
SCALE_S, MIN_S, MAX_S = 2.0, 0.01, 2.0
#: Fixed normalisation ranges of theta (rad) and speed (m/s), as the authors' inference.
FIXED_RANGES = {'theta_rad': (0.0, math.pi), 'speed_mps': (0.0, 10.0)}


def split_by_trace(traces: np.ndarray, val_fraction: float, seed: int) -> np.ndarray:
    """Validation mask: a seeded random ``val_fraction`` of the traces.

    Whole traces, so the overlapping windows of one trace never straddle the split.
    """
    unique = np.unique(traces)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x7A11]))
    n_val = max(1, int(round(val_fraction * len(unique)))) if len(unique) > 1 else 0
    return np.isin(traces, rng.permutation(unique)[:n_val])


def normalisation(x_train: np.ndarray) -> tuple:
    """``(min, span)`` per feature: training range for SINR, fixed for theta and speed."""
    lo, span = np.empty(len(FEATURES)), np.empty(len(FEATURES))
    for i, name in enumerate(FEATURES):
        a, b = FIXED_RANGES.get(name, (float(x_train[..., i].min()),
                                       float(x_train[..., i].max())))
        lo[i], span[i] = a, max(b - a, 1e-6)
    return lo, span


def train(x: np.ndarray, y_s: np.ndarray, val: np.ndarray, *, epochs: int = 100,
          lr: float = 1e-3, batch_size: int = 100, seed: int = 0,
          progress: bool = False) -> tuple:
    """Train on windows ``x`` (N, W, F) and labels ``y_s`` (s); ``(arrays, metrics, history)``."""
    import torch
    from tqdm import tqdm
    from hlwnet_ros.learning.rnn_torch import LAYERS, RnnTorch, export_arrays
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    lo, span = normalisation(x[~val])
    xn = torch.as_tensor((x - lo) / span, dtype=torch.float32)
    yn = torch.as_tensor(y_s / SCALE_S, dtype=torch.float32)
    train_idx = torch.as_tensor(np.flatnonzero(~val))
    val_idx = torch.as_tensor(np.flatnonzero(val))
    model = RnnTorch(len(FEATURES))
    model.init_output_bias(float(yn[train_idx].mean()))
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=10, gamma=0.9)
    history, best = [], (math.inf, None, -1)
    for epoch in tqdm(range(epochs), desc='train rnn', unit='epoch', disable=not progress,
                      file=sys.stderr):
        model.train()
        order = train_idx[torch.randperm(len(train_idx), generator=gen)]
        for start in range(0, len(order), batch_size):
            batch = order[start:start + batch_size]
            opt.zero_grad()
            loss = torch.mean((model(xn[batch])[0] - yn[batch]) ** 2)
            loss.backward()
            opt.step()
        sched.step()
        history.append(_losses(model, xn, yn, train_idx, val_idx))
        if history[-1][1] < best[0]:
            best = (history[-1][1], {k: v.clone() for k, v in model.state_dict().items()},
                    epoch)
    model.load_state_dict(best[1])
    arrays = export_arrays(model, lo, span)
    pred = _seconds(model, xn)
    err = pred - y_s
    metrics = {'best_epoch': best[2], 'train_loss': history[best[2]][0],
               'val_loss': history[best[2]][1], 'val_mae_s': float(np.mean(np.abs(err[val]))),
               'val_error_variance_s2': float(np.var(err[val])),
               'train_mae_s': float(np.mean(np.abs(err[~val]))),
               'n_train': int((~val).sum()), 'n_val': int(val.sum()), 'layers': LAYERS,
               'input_min': lo.tolist(), 'input_span': span.tolist()}
    return arrays, metrics, history


def _losses(model, xn, yn, train_idx, val_idx) -> tuple:
    import torch
    model.eval()
    with torch.no_grad():
        out = model(xn)[0]
        return (float(torch.mean((out[train_idx] - yn[train_idx]) ** 2)),
                float(torch.mean((out[val_idx] - yn[val_idx]) ** 2)))


def _seconds(model, xn) -> np.ndarray:
    import torch
    model.eval()
    with torch.no_grad():
        return np.clip(SCALE_S * model(xn)[0].double().numpy(), MIN_S, MAX_S)


def first_per_type(data: dict, per_type: int = None) -> dict:
    """The first ``per_type`` rows of each AP type (all rows for None), in dataset order."""
    if per_type is None:
        return data
    keep = np.zeros(len(data['ap_type']), dtype=bool)
    for ap_type in np.unique(data['ap_type']):
        keep[np.flatnonzero(data['ap_type'] == ap_type)[:per_type]] = True
    return {name: np.asarray(values)[keep] for name, values in data.items()}


def train_and_export(data_dir, out, *, epochs: int = 100, lr: float = 1e-3,
                     batch_size: int = 100, val_fraction: float = 0.2, seed: int = 0,
                     per_type: int = None, progress: bool = True) -> dict:
    """Build the windows of ``data_dir``, train, write ``out`` and its card; the metadata."""
    import torch
    from hlwnet_ros.learning.model_files import git_commit, save_model
    from hlwnet_ros.learning.msnn_dataset import load_labels
    torch.set_num_threads(1)  # a tiny network: threads only add overhead
    data, data_meta = load_labels(data_dir)
    samples = build_windows(first_per_type(data, per_type), data_meta)
    val = split_by_trace(samples['trace'], val_fraction, seed)
    arrays, metrics, _ = train(samples['x'], samples['label_s'], val, epochs=epochs, lr=lr,
                               batch_size=batch_size, seed=seed, progress=progress)
    meta = {'kind': KIND, 'scenario_hash': data_meta['scenario_hash'],
            'scenario_name': data_meta['scenario_name'], 'layers': metrics['layers'],
            'window': WINDOW, 'features': list(FEATURES), 'output_scale_s': SCALE_S,
            'min_interval_s': MIN_S, 'max_interval_s': MAX_S, 'epochs': epochs, 'lr': lr,
            'batch_size': batch_size, 'seed': seed, 'val_fraction': val_fraction,
            'per_type': per_type,
            'metrics': metrics, 'data_criterion': data_meta['criterion'],
            'data_seed': data_meta['seed'], 'data_shard_key': data_meta['shard_key'],
            'atcnn_sha256': data_meta['atcnn_sha256'], 'git_commit': git_commit(),
            'command': ' '.join(['python -m hlwnet_ros.learning.train_rnn'] + sys.argv[1:])}
    out = Path(out)
    save_model(out, arrays, meta)
    write_card(out.with_suffix('.md'), meta)
    return meta


def write_card(path, meta: dict) -> Path:
    """The model card of an exported RNN."""
    m = meta['metrics']
    text = f"""# RNN interval model (RNN-ATCNN baseline), scenario `{meta['scenario_name']}`

The RNN baseline of MS-ATCNN's Fig. 12 (MODEL.md §8.4): `nn.RNN(3, 32, 3 layers, tanh,
dropout 0.5)` over a {meta['window']}-step (10 ms) window of [SINR to the host (dB), movement
angle theta (rad), speed (m/s)], `Linear(32, 1)`, sigmoid x 2 s, clipped to [0.01, 2] s; one
model for every AP type. The window is reconstructed from the UE's state at the update
instant (positions over the last 90 ms at its current velocity), the same way in training
and inference. Numpy inference and the window: `hlwnet_ros.learning.rnn_inference`; policy
`rnn-atcnn`; the training samples: `hlwnet_ros.learning.rnn_dataset`.

## Data

- labels: the MSNN label dataset `hlwnet dataset msnn --criterion {meta['data_criterion']}`,
  seed {meta['data_seed']}, shard key `{meta['data_shard_key']}`, ATCNN sha256
  `{meta['atcnn_sha256']}`; scenario hash `{meta['scenario_hash']}`
- samples: {meta.get('per_type') or 'all'} per AP type; {meta['val_fraction']} of the traces
  for validation: {m['n_train']} training and {m['n_val']} validation samples

## Training

Adam lr {meta['lr']}, StepLR(10, 0.9), batch {meta['batch_size']}, {meta['epochs']} epochs,
seed {meta['seed']}; MSE on label / 2 s; the best validation epoch ({m['best_epoch']}) is
exported.

| train loss | val loss | train MAE s | val MAE s | val error variance s² |
|---|---|---|---|---|
| {m['train_loss']:.4f} | {m['val_loss']:.4f} | {m['train_mae_s']:.3f} | {m['val_mae_s']:.3f} | \
{m['val_error_variance_s2']:.3f} |

## Command

```
{meta.get('command') or '(not recorded)'}
```

Regenerate with `make models` (the RNN stage follows the MSNN label dataset).
"""
    Path(path).write_text(text, encoding='utf-8')
    return Path(path)


def main(argv=None) -> int:
    """``python -m hlwnet_ros.learning.train_rnn``; returns the exit code."""
    from hlwnet_ros.learning.model_files import shipped_model_path
    p = argparse.ArgumentParser(prog='python -m hlwnet_ros.learning.train_rnn',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--data', required=True, metavar='DIR',
                   help='MSNN label dataset from `hlwnet dataset msnn`')
    p.add_argument('--out', default=str(shipped_model_path('rnn')), metavar='FILE.npz',
                   help='model file (default: the shipped rnn_ji2024.npz)')
    p.add_argument('--epochs', type=int, default=100, help='epochs (default 100)')
    p.add_argument('--lr', type=float, default=1e-3, help='Adam learning rate (1e-3)')
    p.add_argument('--batch-size', type=int, default=100, help='batch size (100)')
    p.add_argument('--seed', type=int, default=0, help='training seed (default 0)')
    p.add_argument('--per-type', type=int, metavar='N',
                   help='use only the first N samples of each AP type (default: all)')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = p.parse_args(argv)
    try:
        if args.epochs < 1 or args.lr <= 0 or args.batch_size < 2 or (args.per_type or 1) < 1:
            raise ConfigError('--epochs must be >= 1, --lr > 0, --batch-size >= 2 and '
                              '--per-type >= 1')
        meta = train_and_export(args.data, args.out, epochs=args.epochs, lr=args.lr,
                                batch_size=args.batch_size, seed=args.seed,
                                per_type=args.per_type, progress=not args.no_progress)
    except HlwnetError as err:
        print(f'train_rnn: error: {err}', file=sys.stderr)
        return err.exit_code
    m = meta['metrics']
    print(f'wrote {args.out}: best epoch {m["best_epoch"]}, val MAE {m["val_mae_s"]:.3f} s, '
          f'val error variance {m["val_error_variance_s2"]:.3f} s^2')
    return 0


if __name__ == '__main__':
    sys.exit(main())
