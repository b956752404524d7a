"""The model card (markdown) written beside a trained ATCNN model file.

``hlwnet train atcnn`` writes the card from the model's metadata; ``hlwnet evaluate atcnn
--card`` replaces its evaluation section with the latest result.
"""

from pathlib import Path

EVAL_START = '<!-- evaluation:start -->'
EVAL_END = '<!-- evaluation:end -->'


def card_path(model_path) -> Path:
    """The card of a model file: same name, ``.md``."""
    return Path(model_path).with_suffix('.md')


def training_card(meta: dict, command: str, size_bytes: int) -> str:
    """Markdown describing data, seed, training and metrics of an exported ATCNN."""
    d, t, m = meta['dataset'], meta['training'], meta['metrics']
    rows = [
        ('scenario', f"`{meta['scenario_name']}`, physics hash `{meta['scenario_hash']}`"),
        ('labels', f"game theory with N_f = {d.get('gt_candidates')} (all APs), the "
                   'scenario allocation (equal share)'),
        ('dataset', f"{d['snapshots']} static snapshots, {d['samples']} target samples, "
                    f"seed {d['seed']}, N_u uniform {d['ues_min']}..{d['ues_max']}"),
        ('split', f"{t['train_samples']} train / {t['val_samples']} validation samples "
                  '(split by snapshot)'),
        ('training', f"Adam lr {t['lr']}, weight decay {t['weight_decay']}, batch "
                     f"{t['batch_size']}, {t['epochs_run']} of at most {t['epochs']} epochs, "
                     f"best epoch {t['best_epoch']}, seed {t['seed']}, condition shuffle "
                     f"{t.get('shuffle_conditions')}"),
        ('best-epoch metrics', f"train loss {m['train_loss']:.4f}, accuracy "
                               f"{m['train_accuracy']:.4f}; validation loss "
                               f"{m['val_loss']:.4f}, accuracy {m['val_accuracy']:.4f}"),
        ('normalisation', 'SNR (dB + 20) / 80; rate log10(Mbps) / 3'),
        ('file', f'{size_bytes / 1e6:.1f} MB float32 `.npz`, git commit '
                 f"`{meta['git_commit']}`, created {meta['created_utc']}, "
                 f"{t['seconds']:.0f} s of training"),
    ]
    table = '\n'.join(f'| {k} | {v} |' for k, v in rows)
    return f"""# ATCNN model card: `{meta.get('scenario_name', '?')}`

Target-condition network (ji2023adaptive; MODEL.md §6) choosing the host AP of one target
UE from the SINR to all {meta['n_aps']} APs and the data rates of all UEs, mirrored to
{meta['n_slots']} slots. Trained here from scratch on our own GT labels; no weights or data
of the authors are used.

| item | value |
|---|---|
{table}

Choices beyond the authors' code: the loss is the cross-entropy of the logits (their code
applies a second softmax); the condition UEs of each training sample come in a random order
(an augmentation: UE indices are arbitrary), validation and inference use index order; the
best epoch is chosen by validation accuracy.

Command:

```
{command}
```

{EVAL_START}
(not evaluated yet: `hlwnet evaluate atcnn --card`)
{EVAL_END}
"""


def evaluation_section(result: dict, command: str) -> str:
    """Markdown of an evaluation result (overall and per N_u bin)."""
    done = result['done']
    lines = [EVAL_START, '## Evaluation on fresh snapshots', '',
             f'{result["snapshots"]} snapshots, {result["samples"]} UEs, seed {result["seed"]}:',
             '', '| N_u | agreement | GT self-agreement | throughput ratio | SSS ratio |',
             '|---|---|---|---|---|',
             _row('all', result)]
    lines += [_row(name, row) for name, row in result['per_ues'].items()]
    lines += ['', f'Done criterion: agreement >= {done["agreement_needed"]:.4f} -> '
                  f'{"met" if done["agreement_ok"] else "NOT met"}; throughput ratio >= 0.90 '
                  f'-> {"met" if done["throughput_ratio_ok"] else "NOT met"}.', '',
              '```', command, '```', EVAL_END]
    return '\n'.join(lines)


def _row(name, row) -> str:
    return (f'| {name} | {row["agreement"]:.4f} | {row["gt_self_agreement"]:.4f} | '
            f'{row["throughput_ratio"]:.4f} | {row["sss_throughput_ratio"]:.4f} |')


def update_evaluation(path, result: dict, command: str) -> None:
    """Replace the evaluation section of the card at ``path`` (append one if missing)."""
    path = Path(path)
    text = path.read_text(encoding='utf-8') if path.is_file() else ''
    section = evaluation_section(result, command)
    if EVAL_START in text and EVAL_END in text:
        head, rest = text.split(EVAL_START, 1)
        text = head + section + rest.split(EVAL_END, 1)[1]
    else:
        text = text.rstrip('\n') + '\n\n' + section + '\n'
    path.write_text(text, encoding='utf-8')
