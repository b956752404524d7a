"""``ablation``: what AP classification and each MSNN input are worth (paper Figs. 6-8).

A held-out label set (``hlwnet dataset msnn`` with a seed the models were not trained on,
the same criterion and the shipped ATCNN) is scored with every shipped MSNN of the
criterion (:func:`hlwnet_ros.learning.msnn_evaluation.evaluate`): the per-type models
(``MSNN``), the one model for all types (``MSNN w/o AP classification``) and the per-type
models with one input removed. y is the error variance (estimate - label, s^2) per AP type
(x = 1..4) and pooled (x = 0), the paper's Fig. 8 metric; ``ci95`` its chi-square-normal
half-width; ``mae_s`` and ``ci80_ms`` (the paper's 80 % interval) ride along. The labels
are generated once and kept beside the trial cache.
"""

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments.outputs import PlotSpec, claim_row, document
from hlwnet_ros.experiments.runner import ExperimentConfig

NAME = 'ablation'
TITLE = 'MSNN error without AP classification and without each input (held-out labels)'
PLOT = PlotSpec(TITLE, 'AP type (0 = all pooled)', 'error variance (s^2)', kind='bar')
#: Series -> (evaluation block, ablation key).
SERIES = {'MSNN': ('per_type', None), 'MSNN w/o AP classification': ('mixed', None),
          'MSNN w/o SINR': ('ablations', 'no-sinr'),
          'MSNN w/o direction': ('ablations', 'no-theta'),
          'MSNN w/o speed': ('ablations', 'no-speed')}
TYPES = {'all': 0, 'I': 1, 'II': 2, 'III': 3, 'IV': 4}
#: The paper's 80 % interval width (ms) relative to the full model's (Fig. 8).
PAPER_CI80_WIDTH = {'MSNN w/o SINR': (697 + 412) / (576 + 406),
                    'MSNN w/o direction': (730 + 479) / (576 + 406),
                    'MSNN w/o speed': (1252 + 417) / (576 + 406)}


@dataclass
class Config(ExperimentConfig):
    """The held-out evaluation (``trials`` is not used)."""

    per_type: int = 2000
    """Held-out samples per AP type (the paper's 2000)."""
    criterion: str = 'paper'
    """Label criterion of the models and of the held-out labels."""
    label_seed: int = 9001
    """Seed of the held-out label traces (must differ from the training data's)."""
    trace_s: float = 10.0
    """Span of the reference instants of one label trace, seconds."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized held-out set (seconds)."""
        return cls(per_type=10, trace_s=2.0)


def held_out_labels(cfg: Config, runner) -> tuple:
    """Generate (or reuse) the held-out label set; ``(data, meta)``."""
    from hlwnet_ros.learning.msnn_dataset import MsnnDatasetConfig, generate, load_labels
    root = (Path(runner.cache.root) / 'msnn-heldout' if runner is not None and runner.cache
            else Path(tempfile.mkdtemp(prefix='hlwnet-heldout-')))
    folder = root / f'{cfg.criterion}-{cfg.label_seed}-{cfg.per_type}-{cfg.trace_s:g}'
    data_cfg = MsnnDatasetConfig(scenario=cfg.load_scenario(), criterion=cfg.criterion,
                                 per_type=cfg.per_type, seed=cfg.label_seed,
                                 trace_s=cfg.trace_s)
    workers = runner.workers if runner is not None else 1
    generate(data_cfg, folder, workers=workers, progress=bool(runner and runner.progress))
    return load_labels(folder)


def series_of(evaluation: dict) -> dict:
    """Series blocks (x = AP type, y = error variance) of an evaluation result."""
    out = {}
    for name, (block_key, ablation) in SERIES.items():
        block = evaluation[block_key] if ablation is None else \
            evaluation['ablations'].get(ablation)
        if not block:
            continue
        rows = sorted((TYPES[t], m) for t, m in block.items() if t in TYPES)
        out[name] = {'x': [x for x, _ in rows],
                     'y': [m['error_variance_s2'] for _, m in rows],
                     'ci95': [_variance_ci(m) for _, m in rows], 'n': [m['n'] for _, m in rows],
                     'mae_s': [m['mae_s'] for _, m in rows],
                     'ci80_ms': [m['ci80_ms'] for _, m in rows]}
    return out


def _variance_ci(m: dict):
    n = m['n']
    return 1.96 * m['error_variance_s2'] * math.sqrt(2.0 / (n - 1)) if n > 1 else None


def claims_of(series: dict, evaluation: dict) -> list:
    """Pooled variance vs Fig. 8, CI80 widths vs the full model, per-type vs mixed."""
    rows = []
    for name, block in paper.PAPER[NAME].items():
        ours = series.get(name, {}).get('y', [None])[0]
        rows.append(claim_row(f'{name}: error variance, all types (s^2)', block['y'][0], ours))
    full = series.get('MSNN')
    for name, ratio in PAPER_CI80_WIDTH.items():
        ours = None
        if full and name in series:
            width = [hi - lo for lo, hi in (series[name]['ci80_ms'][0], full['ci80_ms'][0])]
            ours = width[0] / width[1] if width[1] > 0 else None
        rows.append(claim_row(f'{name}: 80 % interval width / the full model\'s', ratio, ours))
    beats = evaluation['checks']['per_type_beats_mixed']
    rows.append(claim_row('LiFi types where the per-type MSNN beats the mixed one (MAE)', 3,
                          float(sum(bool(v) for v in beats.values())), ('>=', 3)))
    return rows


def run(cfg: Config, runner=None) -> dict:
    """Evaluate every MSNN of the criterion on held-out labels; the experiment document."""
    from hlwnet_ros.learning.msnn_evaluation import evaluate
    from hlwnet_ros.learning.msnn_inference import MsnnSet
    try:
        MsnnSet.load(cfg.criterion, scenario=cfg.load_scenario())  # before any labelling
        data, meta = held_out_labels(cfg, runner)
        evaluation = evaluate(data, meta, criterion=cfg.criterion)
    except ModelFileError as exc:
        return document(NAME, TITLE, cfg.to_dict(), {}, paper.PAPER[NAME], [],
                        skipped={name: f'model file missing: {exc}' for name in SERIES})
    series = series_of(evaluation)
    skipped = {name: 'model not shipped' for name in SERIES if name not in series}
    return document(NAME, TITLE, cfg.to_dict(), series, paper.PAPER[NAME],
                    claims_of(series, evaluation), skipped=skipped,
                    paper_note=paper.NOTES[NAME], held_out=evaluation['held_out'],
                    checks=evaluation['checks'])
