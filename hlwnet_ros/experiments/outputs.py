"""Experiment documents and their four files: ``NAME.json``, ``.csv``, ``.png`` and ``.md``.

A document is ``{"name", "title", "series", "paper", "claims", "config", ...}``:

* ``series``: ``{NAME: {"x": [...], "y": [...], "ci95": [...], ...}}``, ``ci95`` the
  half-width of the 95 % confidence interval of ``y`` (Student t over trials), plus the
  feedback cost per point (``handovers_per_ue_per_s``, ``lb_executions_per_ue_per_s``,
  ``mean_update_interval_ms``) and ``n`` (trials);
* ``paper``: the numbers the paper states (:mod:`~.paper_numbers`), None where none;
* ``claims``: rows ``{"label", "paper", "ours", "ratio", "gate", "passed"}``;
* ``skipped``: series that could not run (e.g. a model file missing) and why.

The PNG redraws the paper's figure with 95 % bands (paper values as hollow markers), the
Markdown puts our numbers beside the paper's with the ratio ours / paper.
"""

import csv
import json
import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional

from hlwnet_ros.experiments.paper_numbers import Claim

#: Per-point feedback-cost keys of a series block (the trial-record keys they average).
COST_KEYS = ('handovers_per_ue_per_s', 'lb_executions_per_ue_per_s')


@dataclass(frozen=True)
class PlotSpec:
    """How to draw an experiment's figure."""

    title: str
    xlabel: str
    ylabel: str
    kind: str = 'line'
    """``line`` (x vs y with bands), ``cdf`` (step curve), ``bar`` (grouped by x) or
    ``custom`` (the experiment's ``write_extra`` draws the PNG)."""
    logy: bool = False


def series_from_results(results, value='throughput_mbps', scale: float = 1.0) -> dict:
    """Series blocks from :class:`~.runner.PointResult` objects (grouped by series name).

    Args:
        results: point results, in the order the series and x values should appear.
        value: the record key averaged into ``y``, or ``'mean_interval'`` for the pooled
            mean update interval.
        scale: factor applied to ``y`` and ``ci95`` (e.g. 1000 for s -> ms).
    """
    blocks = OrderedDict()
    for res in results:
        if res.skipped is not None:
            continue
        block = blocks.setdefault(res.point.series, _empty_block())
        if value == 'mean_interval':
            y, ci = res.mean_interval_s(), res.ci95('mean_update_interval_s')
        else:
            y, ci = res.mean(value), res.ci95(value)
        block['x'].append(res.point.x)
        block['y'].append(_scaled(y, scale))
        block['ci95'].append(_scaled(ci, scale))
        block['n'].append(len(res.records))
        for key in COST_KEYS:
            block[key].append(res.mean(key))
        block['mean_update_interval_ms'].append(_scaled(res.mean_interval_s(), 1000.0))
    return dict(blocks)


def _empty_block() -> dict:
    block = {'x': [], 'y': [], 'ci95': [], 'n': [], 'mean_update_interval_ms': []}
    block.update({key: [] for key in COST_KEYS})
    return block


def _scaled(value, scale):
    return None if value is None else float(value) * scale


def skipped_from_results(results) -> dict:
    """``{series: reason}`` of the points that could not run."""
    return {r.point.series: r.skipped for r in results if r.skipped is not None}


def value_at(series: dict, name: str, x) -> Optional[float]:
    """The y value of series ``name`` at ``x`` (None if absent)."""
    block = series.get(name)
    if block is None:
        return None
    for xi, yi in zip(block['x'], block['y']):
        if xi == x:
            return yi
    return None


def claim_row(label: str, paper, ours, gate=None) -> dict:
    """One claims-table row: ratio ours / paper and the gate verdict (None if not set)."""
    ratio = ours / paper if ours is not None and paper not in (None, 0) else None
    passed = None
    if gate is not None and ours is not None:
        op, limit = gate
        passed = bool(ours >= limit) if op == '>=' else bool(ours <= limit)
    return {'label': label, 'paper': paper, 'ours': ours, 'ratio': ratio,
            'gate': None if gate is None else f'{gate[0]} {gate[1]:g}', 'passed': passed}


def evaluate_claim(claim: Claim, series: dict) -> dict:
    """The claims row of ``claim`` on our ``series``."""
    return claim_row(claim.label, claim.paper, _claim_value(claim, series), claim.gate)


def _claim_value(claim: Claim, series: dict) -> Optional[float]:
    if claim.x is not None:
        num = value_at(series, claim.num, claim.x)
        if claim.den is None:
            return num
        den = value_at(series, claim.den, claim.x)
        return num / den if num is not None and den else None
    if claim.num not in series or claim.den not in series:
        return None
    ratios = [value_at(series, claim.num, x) / value_at(series, claim.den, x)
              for x in series[claim.num]['x']
              if value_at(series, claim.den, x) and value_at(series, claim.num, x) is not None]
    if not ratios:
        return None
    return min(ratios) if claim.reduce == 'min' else max(ratios)


def document(name: str, title: str, config: dict, series: dict, paper: dict,
             claims: List[dict], **extra) -> dict:
    """Assemble the experiment document described in the module docstring."""
    from hlwnet_ros.engine.trials import code_version
    doc = {'name': name, 'title': title, 'series': series, 'paper': paper, 'claims': claims,
           'config': dict(config, version=code_version())}
    doc.update(extra)
    return doc


# --- writers -----------------------------------------------------------------------------
def write_all(out_dir, doc: dict, plot: PlotSpec) -> List[Path]:
    """Write ``NAME.json``, ``NAME.csv``, ``NAME.png`` and ``NAME.md``; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = out_dir / doc['name']
    paths = [stem.with_suffix('.json'), stem.with_suffix('.csv'), stem.with_suffix('.png'),
             stem.with_suffix('.md')]
    write_json(paths[0], doc)
    write_csv(paths[1], doc)
    write_png(paths[2], doc, plot)
    paths[3].write_text(markdown(doc, plot), encoding='utf-8')
    return paths


def write_json(path, doc: dict) -> None:
    """The document as JSON (NaN written as null)."""
    Path(path).write_text(json.dumps(_clean(doc), indent=2) + '\n', encoding='utf-8')


def _clean(value):
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, 'item'):  # numpy scalars
        return _clean(value.item())
    return value


def write_csv(path, doc: dict) -> None:
    """One row per (series, x): ours, CI, the paper's value and the feedback cost."""
    columns = ['series', 'x', 'y', 'ci95', 'n', 'paper', 'mean_update_interval_ms',
               *COST_KEYS]
    with open(path, 'w', newline='', encoding='utf-8') as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for name, block in doc['series'].items():
            for i, x in enumerate(block['x']):
                row = [name, x, block['y'][i], _get(block, 'ci95', i), _get(block, 'n', i),
                       _paper_at(doc, name, x), _get(block, 'mean_update_interval_ms', i)]
                row += [_get(block, key, i) for key in COST_KEYS]
                writer.writerow(['' if v is None else v for v in row])


def _get(block: dict, key: str, i: int):
    values = block.get(key)
    return values[i] if values is not None and i < len(values) else None


def _paper_at(doc: dict, name: str, x):
    return value_at(doc.get('paper', {}), name, x)


def write_png(path, doc: dict, plot: PlotSpec) -> None:
    """The figure: our series with 95 % bands, the paper's stated values as hollow markers."""
    if plot.kind == 'custom':
        return
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    names = list(doc['series'])
    for k, name in enumerate(names):
        _draw_series(ax, doc['series'][name], name, colours[k % len(colours)], plot, k,
                     len(names))
        paper = doc.get('paper', {}).get(name)
        if paper:
            shift = _bar_offset(k, len(names)) if plot.kind == 'bar' else 0.0
            pts = [(x + shift, y) for x, y in zip(paper['x'], paper['y']) if y is not None]
            if pts:
                ax.plot(*zip(*pts), linestyle='none', marker='D', markersize=8,
                        markerfacecolor='none', color=colours[k % len(colours)],
                        label=f'{name} (paper)')
    ax.set_title(plot.title, fontsize=10)
    ax.set_xlabel(plot.xlabel)
    ax.set_ylabel(plot.ylabel)
    if plot.logy:
        ax.set_yscale('log')
    ax.grid(True, alpha=0.3)
    if names:
        ax.legend(fontsize=7, loc='best')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _draw_series(ax, block, name, colour, plot: PlotSpec, k: int, n_series: int) -> None:
    pts = [(x, y, c or 0.0) for x, y, c in zip(block['x'], block['y'], block['ci95'])
           if y is not None]
    if not pts:
        return
    x, y, ci = (list(v) for v in zip(*pts))
    if plot.kind == 'cdf':
        ax.step(x, y, where='post', color=colour, label=name)
        ax.fill_between(x, [max(0.0, a - c) for a, c in zip(y, ci)],
                        [min(1.0, a + c) for a, c in zip(y, ci)], step='post',
                        color=colour, alpha=0.12)
    elif plot.kind == 'bar':
        pos = [xi + _bar_offset(k, n_series) for xi in x]
        ax.bar(pos, y, width=0.8 / max(1, n_series), yerr=ci, color=colour, label=name,
               capsize=2)
    else:
        ax.plot(x, y, marker='o', markersize=4, color=colour, label=name)
        ax.fill_between(x, [a - c for a, c in zip(y, ci)], [a + c for a, c in zip(y, ci)],
                        color=colour, alpha=0.12)


def _bar_offset(k: int, n_series: int) -> float:
    """Offset along x of series ``k``'s bar in a group of ``n_series`` (total width 0.8)."""
    width = 0.8 / max(1, n_series)
    return (k - (n_series - 1) / 2) * width


def markdown(doc: dict, plot: PlotSpec) -> str:
    """Our numbers beside the paper's: results, claims, feedback cost, skipped series."""
    lines = [f'# {doc["name"]}: {doc["title"]}', '', _config_line(doc['config']), '']
    lines += _claims_table(doc.get('claims', []))
    lines += ['## Results', '', f'{plot.ylabel} vs {plot.xlabel}; ours = mean over trials, '
              '± = 95 % CI half-width; ratio = ours / paper.', '',
              '| series | x | ours | ± | paper | ratio | trials |',
              '|---|---|---|---|---|---|---|']
    for name, block in doc['series'].items():
        for i in _shown(len(block['x'])):
            x = block['x'][i]
            paper = _paper_at(doc, name, x)
            y = block['y'][i]
            ratio = y / paper if y is not None and paper else None
            lines.append(f'| {name} | {_fmt(x)} | {_fmt(y)} | {_fmt(_get(block, "ci95", i))} |'
                         f' {_fmt(paper)} | {_fmt(ratio, 3)} | {_fmt(_get(block, "n", i))} |')
    lines += [''] + _cost_table(doc['series'])
    for key in ('notes', 'paper_note'):
        if doc.get(key):
            lines += [f'Note: {doc[key]}', '']
    if doc.get('skipped'):
        lines += ['## Skipped series', '']
        lines += [f'- {name}: {why}' for name, why in doc['skipped'].items()] + ['']
    return '\n'.join(lines).rstrip() + '\n'


def _config_line(config: dict) -> str:
    keep = {k: v for k, v in config.items() if k != 'version' and not isinstance(v, dict)}
    text = ', '.join(f'{k}={v}' for k, v in keep.items())
    version = config.get('version', {})
    return f'Config: {text}. Code: {version.get("package")} ({version.get("git_commit")}).'


def _claims_table(claims: List[dict]) -> list:
    if not claims:
        return []
    lines = ['## The paper\'s claims', '', '| claim | paper | ours | ours / paper | gate | '
             'pass |', '|---|---|---|---|---|---|']
    for c in claims:
        verdict = {None: '', True: 'yes', False: '**no**'}[c['passed']]
        lines.append(f'| {c["label"]} | {_fmt(c["paper"], 3)} | {_fmt(c["ours"], 3)} | '
                     f'{_fmt(c["ratio"], 3)} | {c["gate"] or ""} | {verdict} |')
    return lines + ['']


def _cost_table(series: dict) -> list:
    if not any(block.get(COST_KEYS[0]) for block in series.values()):
        return []
    lines = ['## Feedback cost', '', 'Per UE per second: handovers and LB executions '
             '(decisions); mean update interval in ms.', '',
             '| series | x | handovers | LB executions | mean interval ms |',
             '|---|---|---|---|---|']
    for name, block in series.items():
        for i in _shown(len(block['x'])):
            x = block['x'][i]
            lines.append(f'| {name} | {_fmt(x)} | {_fmt(_get(block, COST_KEYS[0], i), 4)} | '
                         f'{_fmt(_get(block, COST_KEYS[1], i), 3)} | '
                         f'{_fmt(_get(block, "mean_update_interval_ms", i))} |')
    return lines + ['']


def _shown(n: int, most: int = 21) -> range:
    """Row indices for a table: all of them, or about ``most`` evenly spaced (long CDFs)."""
    return range(n) if n <= most else range(0, n, -(-n // (most - 1)))


def _fmt(value, digits: int = 1) -> str:
    if value is None:
        return '-'
    if isinstance(value, float):
        if value != 0 and abs(value) < 10 ** -digits:
            return f'{value:.2e}'
        return f'{value:.{digits}f}' if digits > 1 or abs(value) < 1e6 else f'{value:.3g}'
    return str(value)
