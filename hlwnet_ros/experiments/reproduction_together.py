"""REPRODUCTION.md's section on Table III, Fig. 5 and Fig. 9 together (issue 13).

Which of the three claims the shipped default MSNN meets at once, measured: Table III's
intervals from ``intervals`` (the in-run mean, 50 UEs), Fig. 5's mean gap from ``gap-cdf``,
Fig. 9's ratio from ``update-schemes``, and beside them the gap decomposition's oracle (a
perfect MSNN of the same labels), its ceiling at Table III's intervals and the best
candidate of its ranking. Closeness to both Table III and Fig. 5 is the issue's

    c = max(largest |interval / Table III - 1| / 25 %, mean gap / 5 %),

c <= 1 meeting both gates. Everything is read from the documents; a missing one is said.
"""

import re

import numpy as np

from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments.outputs import value_at

TITLE = 'What this simulator reproduces together: Table III, Fig. 5 and Fig. 9'
#: Fig. 5's gate on the mean gap, percent.
GAP_GATE_PCT = 5.0


def closeness(intervals_ms, mean_gap_pct):
    """The issue's c from intervals per v-bar 1..5 (ms) and the mean gap (%); None if unknown."""
    if mean_gap_pct is None or not intervals_ms or any(i is None for i in intervals_ms):
        return None
    worst = max(abs(i / t - 1.0) for i, t in zip(intervals_ms, paper.TABLE_III_MS))
    return max(worst / paper.INTERVAL_TOLERANCE, mean_gap_pct / GAP_GATE_PCT)


def shipped_default() -> dict:
    """Criterion and label tolerance dG of the shipped default MSNNs (from their files)."""
    from hlwnet_ros.learning.model_files import MODELS_DIR, load_model
    from hlwnet_ros.learning.msnn_labels import DEFAULT_CRITERION, DEGRADATION
    out = {'criterion': DEFAULT_CRITERION, 'degradation': None, 'sha256': {}}
    try:
        _, meta = load_model(MODELS_DIR / f'msnn_{DEFAULT_CRITERION}_type1.npz', 'msnn')
    except Exception:  # noqa: BLE001 (no file: say so in the report)
        return out
    found = re.search(r'--degradation\s+([0-9.eE+-]+)', meta.get('data_command') or '')
    out['degradation'] = float(found.group(1)) if found else DEGRADATION
    return out


def _gap_by_speed(doc):
    runs = (doc or {}).get('runs') or []
    speeds = sorted({r['speed_mps'] for r in runs})
    return {v: float(np.mean([r['gap_pct'] for r in runs if r['speed_mps'] == v]))
            for v in speeds}


def _claim(doc, start):
    for c in (doc or {}).get('claims', []):
        if c['label'].startswith(start):
            return c
    return None


def _f(value, digits=1):
    return '-' if value is None else f'{value:.{digits}f}'


def _verdict(passed):
    return {None: 'not measured', True: 'pass', False: '**no**'}[passed]


def _engine_row(name, series, gap_doc, schemes_doc, intervals_doc):
    """(label, intervals, worst deviation, mean gap, Fig. 9 ratio, c) of one engine MSNN."""
    ivs = [value_at((intervals_doc or {}).get('series', {}), series, v) for v in paper.SPEEDS]
    stats = (gap_doc or {}).get('gap_stats') or {}
    gap = stats.get('mean_pct')
    worst = None if any(i is None for i in ivs) else max(
        abs(i / t - 1.0) for i, t in zip(ivs, paper.TABLE_III_MS))
    fig9 = _claim(schemes_doc, 'MS-ATCNN / ATCNN@Aver at 5 m/s')
    return {'label': name, 'intervals': ivs, 'worst': worst, 'gap': gap,
            'fig9': fig9['ours'] if fig9 else None, 'c': closeness(ivs, gap)}


def _oracle_row(label, rank_row):
    ivs = [rank_row['interval_ms'].get(f'{v:g}') for v in paper.SPEEDS]
    return {'label': label, 'intervals': ivs, 'worst': rank_row['worst_interval_deviation'],
            'gap': rank_row['mean_gap_pct'], 'fig9': None, 'c': rank_row['c']}


def _find_rank(ranking, criterion, degradation, cap_s=2.0):
    for r in ranking:
        if (r['criterion'] == criterion and degradation is not None
                and abs(r['degradation'] - degradation) < 1e-9 and r.get('cap_s') == cap_s):
            return r
    return None


def section(docs: dict) -> list:
    """The section's Markdown lines."""
    intervals, gap, schemes = (docs.get(n) for n in ('intervals', 'gap-cdf', 'update-schemes'))
    decomposition = docs.get('gap-decomposition') or {}
    ranking = [r for r in decomposition.get('ranking', []) if r.get('c') is not None]
    shipped = shipped_default()
    crit, dg = shipped['criterion'], shipped['degradation']
    dg_text = '?' if dg is None else f'{100 * dg:g} %'
    lines = [f'## {TITLE}', '',
             f'The shipped default MSNNs are the `{crit}`-criterion ones at dG = {dg_text} '
             '(`make models`; the candidate with the smallest c in the oracle\'s ranking '
             'below, before any training). c = max(largest |interval / Table III - 1| / 25 % '
             'over v = 1..5 m/s, mean gap / 5 %); c <= 1 meets Table III and Fig. 5 together. '
             'Intervals: `intervals` (in-run mean, 50 UEs); mean gap: `gap-cdf` (its '
             f'{((gap or {}).get("gap_stats") or {}).get("runs", "-")} runs); Fig. 9: '
             '`update-schemes` (MS-ATCNN / ATCNN@Aver at 5 m/s, gate >= 1.05).', '']
    rows = [_engine_row(f'MS-ATCNN, shipped default (`{crit}`, dG {dg_text})', 'MS-ATCNN',
                        gap, schemes, intervals)]
    other = 'paper' if crit != 'paper' else 'ji2024'
    rows.append(_engine_row(f'MS-ATCNN, `{other}` MSNN', f'MS-ATCNN ({other} labels)',
                            docs.get(f'gap-cdf-{other}-labels'),
                            docs.get(f'update-schemes-{other}-labels'), intervals))
    own = _find_rank(ranking, crit, dg)
    if own:
        rows.append(_oracle_row(f'oracle of the shipped labels (`{crit}`, dG {dg_text}, 2 s '
                                'cap: a perfect MSNN of them)', own))
    if ranking:
        best = ranking[0]
        cap = 'no cap' if best.get('cap_s') is None else f'{best["cap_s"]:g} s cap'
        rows.append(_oracle_row(f'best oracle candidate (`{best["criterion"]}`, dG '
                                f'{100 * best["degradation"]:g} %, {cap})', best))
    lines += ['| schedule | interval ms at 1 / 2 / 3 / 4 / 5 m/s (Table III: '
              + ' / '.join(str(t) for t in paper.TABLE_III_MS) + ') | worst deviation | '
              'mean gap % | Fig. 9 ratio | c |', '|---|---|---|---|---|---|']
    for r in rows:
        ivs = ' / '.join(_f(i, 0) for i in r['intervals'])
        lines.append(f'| {r["label"]} | {ivs} | {_f(r["worst"], 2)} | {_f(r["gap"], 2)} | '
                     f'{_f(r["fig9"], 3)} | {_f(r["c"], 2)} |')
    lines += [''] + _gates(rows[0], own, decomposition, gap, schemes)
    lines += _ceiling(decomposition, _gap_by_speed(gap))
    return lines + ['']


def _gates(row, own, decomposition, gap_doc, schemes_doc) -> list:
    """Each gate against the shipped default: pass, or the measured reason beside the oracle."""
    table3 = None if row['worst'] is None else (
        row['worst'] <= paper.INTERVAL_TOLERANCE
        and all(a > b for a, b in zip(row['intervals'], row['intervals'][1:])))
    fig5 = None if row['gap'] is None else row['gap'] <= GAP_GATE_PCT
    fig9 = _claim(schemes_doc, 'MS-ATCNN / ATCNN@Aver at 5 m/s')
    highest = _claim(schemes_doc, 'ATCNN@10ms / MS-ATCNN')
    out = [f'- Table III (`intervals`, within 25 % at every v and decreasing): '
           f'{_verdict(table3)}; worst deviation {_f(row["worst"], 2)}'
           + (f' (the oracle of the same labels: {_f(own["worst_interval_deviation"], 2)})'
              if own else '') + '.',
           f'- Fig. 5 (`gap-cdf`, mean gap <= 5 %): {_verdict(fig5)}; {_f(row["gap"], 2)} %'
           + (f' (the oracle of the same labels: {_f(own["mean_gap_pct"], 2)} %; the ceiling '
              'below bounds any per-UE interval model at Table III\'s intervals)' if own
              else '') + '.',
           f'- Fig. 9 (`update-schemes`, MS-ATCNN / ATCNN@Aver at 5 m/s >= 1.05): '
           f'{_verdict(fig9["passed"] if fig9 else None)}; {_f(fig9["ours"] if fig9 else None, 3)}'
           + (f'; ATCNN@10ms / MS-ATCNN lowest over v {_f(highest["ours"], 3)} '
              f'({_verdict(highest["passed"])} of >= 1)' if highest else '') + '.']
    together = [name for name, ok in (('Table III', table3), ('Fig. 5', fig5),
                                      ('Fig. 9', fig9['passed'] if fig9 else None)) if ok]
    missing = [name for name, ok in (('Table III', table3), ('Fig. 5', fig5),
                                     ('Fig. 9', fig9['passed'] if fig9 else None))
               if ok is None]
    best = min((r['c'] for r in decomposition.get('ranking', []) if r.get('c') is not None),
               default=None)
    out.append('- Together, with the shipped default, of Table III, Fig. 5 and Fig. 9 it '
               f'meets: {", ".join(together) or "none"}'
               + (f' (not measured: {", ".join(missing)})' if missing else '') + '; its c = '
               f'{_f(row["c"], 2)}. '
               + ('' if best is None else
                  (f'None of the ranked oracle candidates reaches c <= 1 in this physics (the '
                   f'oracle\'s best c = {best:.2f}).' if best > 1
                   else f'The oracle\'s best c = {best:.2f} <= 1.')))
    return out + ['']


def _best_read(decomposition, v, interval_ms):
    """Smallest gap of the capped oracle curves and the frontier at ``interval_ms`` (or None)."""
    from hlwnet_ros.experiments.gap_decomposition import read_curve
    curves = [c[v] for c in (decomposition.get('oracle') or {}).values() if v in c]
    curves += [decomposition['frontier'][v]] if v in (decomposition.get('frontier') or {}) else []
    reads = [g for g in (read_curve(c, interval_ms) for c in curves) if g is not None]
    return min(reads) if reads else None


def _ceiling(decomposition, gap_by_speed) -> list:
    ceiling = decomposition.get('ceiling') or {}
    if not ceiling:
        return ['The ceiling: not measured (no `gap-decomposition.json`).', '']
    short = 1.0 - paper.INTERVAL_TOLERANCE
    per_speed = (decomposition.get('population') or {}).get('per_speed') or {}
    lines = ['The ceiling, measured (`gap-decomposition`, figure `results/gap-decomposition.png`'
             ', tables in `results/gap-decomposition.md`): the smallest gap any per-UE '
             'interval model (2 s cap) has at Table III\'s mean interval, read on the oracle '
             'curves, beside ATCNN at that fixed interval and the shipped MSNN\'s measured gap '
             '(`gap-cdf`, per v):', '',
             f'| v (m/s) | Table III ms | ceiling gap % (best criterion) | ATCNN at that fixed '
             f'interval, gap % | best oracle or frontier gap % at {100 * short:g} % of Table III '
             '| shipped MS-ATCNN gap % |', '|---|---|---|---|---|---|']
    weighted, runs = 0.0, 0
    for v, c in ceiling.items():
        target = c.get('table_iii_ms')
        low = _best_read(decomposition, v, short * target) if target else None
        if low is not None and per_speed.get(v):
            weighted, runs = weighted + low * per_speed[v], runs + per_speed[v]
        lines.append(f'| {v} | {target or "-"} | {_f(c.get("best"))} | '
                     f'{_f(c.get("frontier"))} | {_f(low)} | '
                     f'{_f(gap_by_speed.get(float(v)))} |')
    if runs:
        lines += ['', f'At {100 * short:g} % of Table III\'s intervals (the shortest the Table '
                  'III gate allows), the best of the oracle curves and the frontier averages '
                  f'{weighted / runs:.1f} % over this population\'s runs (Fig. 5\'s gate: 5 %): '
                  + ('no schedule on these curves meets Table III and Fig. 5 together.'
                     if weighted / runs > GAP_GATE_PCT else
                     'a schedule on these curves could meet both.')]
    return lines + ['']
