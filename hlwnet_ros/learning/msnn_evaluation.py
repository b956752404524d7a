"""``hlwnet evaluate msnn --data DIR --json OUT``: MSNN accuracy on held-out labels, model cards.

Error = estimate - label, in seconds, per AP type (``I`` .. ``IV``) and pooled (``all``):

* ``per_type``: each type's dedicated model on its own samples;
* ``mixed``: the one model without AP classification, on the same samples;
* ``ablations``: ``full`` (the per-type models) and each input removed in turn
  (``no-sinr``, ``no-theta``, ``no-speed``, per-type models on two inputs).

Every entry gives ``mae_s``, ``error_variance_s2``, ``ci80_ms`` ([10th, 90th] percentile of
the error, ms, the paper's 80 % confidence interval), ``mean_error_s``, ``n`` and
``val_over_train_loss`` (final validation over training loss of the model; the mean over the
four models for pooled entries). ``checks`` holds the acceptance tests: the per-type model
beats the mixed one on every LiFi type, and validation loss is within 20 % of training loss.
"""

import json
import sys
from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ConfigError, ModelFileError
from hlwnet_ros.learning.model_files import MODELS_DIR
from hlwnet_ros.learning.msnn_inference import AP_TYPES, MIXED_TYPE, MsnnModel, model_name

TYPE_NAMES = {1: 'I', 2: 'II', 3: 'III', 4: 'IV'}
ABLATION_NAMES = ('no-sinr', 'no-theta', 'no-speed')
#: Validation loss may exceed training loss by this factor at most (done-when criterion).
MAX_VAL_OVER_TRAIN = 1.2
_CARD_MARK = '<!-- held-out evaluation -->'


def error_metrics(errors_s: np.ndarray, ratio=None) -> dict:
    """Summary of errors (estimate - label, seconds)."""
    e = np.asarray(errors_s, dtype=float)
    lo, hi = np.percentile(e, [10, 90]) if len(e) else (np.nan, np.nan)
    return {'n': int(len(e)), 'mae_s': float(np.mean(np.abs(e))),
            'mean_error_s': float(np.mean(e)), 'error_variance_s2': float(np.var(e)),
            'ci80_ms': [float(1e3 * lo), float(1e3 * hi)],
            'val_over_train_loss': None if ratio is None else float(ratio)}


def _ratio(model: MsnnModel) -> float:
    return model.meta.get('metrics', {}).get('val_over_train_loss')


def _load(models_dir, criterion, ap_type, ablation=None) -> MsnnModel:
    return MsnnModel.load(Path(models_dir) / f'{model_name(criterion, ap_type, ablation)}.npz')


def _errors(model: MsnnModel, data: dict, rows: np.ndarray) -> np.ndarray:
    x = np.column_stack([data[f][rows] for f in model.features])
    return model.predict(x) - data['label_s'][rows]


def _per_type_block(models: dict, data: dict) -> dict:
    """Metrics per type of a {type: model} set, plus the pooled ``all``."""
    block, pooled = {}, []
    for ap_type, model in models.items():
        rows = data['ap_type'] == ap_type
        if rows.any():
            err = _errors(model, data, rows)
            block[TYPE_NAMES[ap_type]] = error_metrics(err, _ratio(model))
            pooled.append(err)
    ratios = [_ratio(m) for m in models.values() if _ratio(m) is not None]
    block['all'] = error_metrics(np.concatenate(pooled), np.mean(ratios) if ratios else None)
    return block


def evaluate(data: dict, data_meta: dict, models_dir=None, criterion=None) -> dict:
    """Evaluate every MSNN of ``criterion`` (default: the dataset's) on ``data``."""
    models_dir = Path(models_dir) if models_dir is not None else MODELS_DIR
    criterion = criterion or data_meta['criterion']
    full = {t: _load(models_dir, criterion, t) for t in AP_TYPES}
    mixed = _load(models_dir, criterion, MIXED_TYPE)
    out = {'criterion': criterion, 'data_seed': data_meta.get('seed'),
           'data_criterion': data_meta.get('criterion'), 'models_dir': str(models_dir),
           'per_type': _per_type_block(full, data),
           'mixed': _per_type_block({t: mixed for t in AP_TYPES}, data)}
    out['mixed']['all']['val_over_train_loss'] = _ratio(mixed)
    out['ablations'] = {'full': out['per_type']}
    for ablation in ABLATION_NAMES:
        try:
            models = {t: _load(models_dir, criterion, t, ablation) for t in AP_TYPES}
        except ModelFileError:
            continue  # ablations not trained: the table lists what exists
        out['ablations'][ablation] = _per_type_block(models, data)
    out['held_out'] = all(m.meta.get('data_shard_key') != data_meta.get('shard_key')
                          for m in full.values())
    out['checks'] = _checks(out, list(full.values()) + [mixed])
    return out


def _checks(out: dict, models) -> dict:
    lifi = [TYPE_NAMES[t] for t in (1, 2, 3)]
    beats = {name: out['per_type'][name]['mae_s'] < out['mixed'][name]['mae_s']
             for name in lifi if name in out['per_type']}
    ratios = [_ratio(m) for m in models if _ratio(m) is not None]
    return {'per_type_beats_mixed': beats,
            'per_type_beats_mixed_all_lifi': bool(beats) and all(beats.values()),
            'max_val_over_train_loss': max(ratios) if ratios else None,
            'val_within_20pct': bool(ratios) and max(ratios) <= MAX_VAL_OVER_TRAIN}


# --- model cards -------------------------------------------------------------------------
def write_card(models_dir, criterion: str, evaluation: dict = None) -> Path:
    """Write ``msnn_<criterion>.md`` describing every model of ``criterion`` in the folder.

    The held-out section is kept from an existing card unless ``evaluation`` replaces it.
    """
    models_dir = Path(models_dir)
    path = models_dir / f'msnn_{criterion}.md'
    held_out = ''
    if evaluation is not None:
        held_out = _evaluation_markdown(evaluation)
    elif path.is_file() and _CARD_MARK in path.read_text():
        held_out = path.read_text().split(_CARD_MARK, 1)[1]
    metas = [(f.name, MsnnModel.load(f).meta)
             for f in models_dir.glob(f'msnn_{criterion}_*.npz')]
    # Per-type models first, then the mixed one, then the ablations.
    metas.sort(key=lambda nm: (nm[1].get('ablation') or '', nm[1].get('ap_type') == 0, nm[0]))
    if not metas:
        raise ConfigError(f'no msnn_{criterion}_*.npz models in {models_dir}')
    text = _card_header(criterion, metas) + _CARD_MARK + held_out
    path.write_text(text.rstrip() + '\n')
    return path


def _card_header(criterion: str, metas) -> str:
    first = metas[0][1]
    lines = [
        f'# MSNN models, criterion `{criterion}`', '',
        'Update-interval networks of MS-ATCNN (Ji & Wu, MODEL.md §8): 3-16-4-1, ReLU, '
        'sigmoid x 2 s, clipped to [0.01, 2] s; inputs SINR to the host AP (dB), movement '
        'angle theta in [0, pi] (rad), speed (m/s). BatchNorm and the input normalisation '
        'are folded into the linear layers of the `.npz` files (numpy inference: '
        '`hlwnet_ros.learning.msnn_inference`).', '',
        '## Data', '',
        f'- labels: criterion `{criterion}`, seed {first.get("data_seed")}, '
        f'{first.get("data_per_type")} samples per AP type, shard key '
        f'`{first.get("data_shard_key")}`; mean label per type (s): {_label_means(first)}',
        f'- scenario `{first.get("scenario_name")}` (physics hash '
        f'`{first.get("scenario_hash")}`), ATCNN sha256 `{first.get("atcnn_sha256")}`',
        f'- training: {first.get("epochs")} epochs, Adam lr {first.get("lr")}, batch '
        f'{first.get("batch_size")}, BatchNorm {first.get("batchnorm_folded")}, '
        f'validation = {first.get("val_fraction")} of the UE tracks, training seed '
        f'{first.get("train_seed", first.get("seed"))} (model k of the job list: seed + k)', '',
        '## Models (training / validation split)', '',
        '| file | inputs | n train | n val | train loss | val loss | val/train | val MAE s |',
        '|---|---|---|---|---|---|---|---|']
    for name, meta in metas:
        m = meta['metrics']
        lines.append(f'| {name} | {", ".join(meta["features"])} | {m["n_train"]} | '
                     f'{m["n_val"]} | {m["train_loss"]:.4f} | {m["val_loss"]:.4f} | '
                     f'{m["val_over_train_loss"]:.2f} | {m["val_mae_s"]:.3f} |')
    lines += ['', '## Commands', '', '```', first.get('data_command') or '(not recorded)',
              first.get('command') or '(not recorded)', '```',
              '', 'Regenerate everything with `make models`.', '', '']
    return '\n'.join(lines)


def _label_means(meta: dict) -> str:
    stats = meta.get('label_stats') or {}
    return ', '.join(f'{TYPE_NAMES[int(t)]} {st["mean_label_s"]:.2f}'
                     for t, st in sorted(stats.items())) or '?'


def _evaluation_markdown(ev: dict) -> str:
    lines = ['', f'## Held-out evaluation (data seed {ev.get("data_seed")}, '
                 f'held out: {ev.get("held_out")})', '',
             '```', ev.get('data_command') or '', ev.get('command') or '', '```', '',
             '| models | type | n | MAE s | error var s² | CI80 ms | val/train |',
             '|---|---|---|---|---|---|---|']
    blocks = [('per-type', ev['per_type']), ('mixed', ev['mixed'])]
    blocks += [(name, block) for name, block in ev['ablations'].items() if name != 'full']
    for label, block in blocks:
        for type_name, m in block.items():
            ratio = m['val_over_train_loss']
            lines.append(f'| {label} | {type_name} | {m["n"]} | {m["mae_s"]:.3f} | '
                         f'{m["error_variance_s2"]:.3f} | [{m["ci80_ms"][0]:.0f}, '
                         f'{m["ci80_ms"][1]:.0f}] | '
                         f'{"-" if ratio is None else f"{ratio:.2f}"} |')
    lines += ['', f'Checks: `{json.dumps(ev["checks"], sort_keys=True)}`', '']
    return '\n'.join(lines)


# --- CLI ---------------------------------------------------------------------------------
def add_evaluate_arguments(parser) -> None:
    """Flags of ``hlwnet evaluate msnn``."""
    parser.add_argument('--data', required=True, metavar='DIR',
                        help='held-out label dataset from `hlwnet dataset msnn` (another seed)')
    parser.add_argument('--json', metavar='OUT', help='write the metrics as JSON to OUT')
    parser.add_argument('--models', default=str(MODELS_DIR), metavar='DIR',
                        help='folder of the msnn_*.npz models (default: the shipped ones)')
    parser.add_argument('--criterion', choices=('paper', 'ji2024'),
                        help="models of this criterion (default: the dataset's)")
    parser.add_argument('--card', action='store_true',
                        help='also write the results into the model card msnn_<criterion>.md')


def run_evaluate(args) -> int:
    """Handler of ``hlwnet evaluate msnn``: print the table, write JSON and the card."""
    from hlwnet_ros.learning.msnn_dataset import cli_command, load_labels
    data, meta = load_labels(args.data)
    ev = evaluate(data, meta, args.models, args.criterion)
    ev.update(command=cli_command(), data_command=meta.get('command'))
    if not ev['held_out']:
        print('warning: these labels are the training data of the models, not held out',
              file=sys.stderr)
    print(_evaluation_markdown(ev))
    if args.json:
        Path(args.json).write_text(json.dumps(ev, indent=2, sort_keys=True) + '\n')
    if args.card:
        print(f'updated {write_card(args.models, ev["criterion"], ev)}')
    return 0
