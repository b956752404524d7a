"""``gap-decomposition``: which part of MS-ATCNN opens its gap to the ideal ATCNN@10ms.

The population is gap-cdf's (:func:`~.gap_cdf.draws`: run k has seed + k, N_u uniform in
10..100, v-bar in 1..5 m/s; ``--trials K`` takes the first K of the same draws). Each run is
recorded once (:mod:`.gap_replay`: the world and the ATCNN@10ms and GT hosts at every step,
2.01 s past the end for the look-ahead) and every schedule is evaluated on that recording,
exactly as the engine would run it (a test checks ATCNN@D and MS-ATCNN against the engine
to the last bit; MS-ATCNN can differ where ATCNN's batched and one-target passes split a
near-tie). Every gap is (thr(ATCNN@10ms) - thr(X)) / thr(ATCNN@10ms) in %, per run,
averaged over the runs of each v-bar, with the mean update interval pooled over updates.

1. **Frontier**: ATCNN at fixed intervals (:data:`INTERVALS_MS`); also GT at the same.
2. **Oracle intervals**: each UE, at each of its updates, holds ATCNN's host for its label
   at that instant (:func:`~.gap_replay.oracle_labels`, criteria ``paper``, ``ji2024`` and
   ``network``, dG in :data:`DEGRADATIONS`); the **ceiling** is each criterion's
   (interval, gap) curve read at Table III's interval (linear in the interval, only inside
   the swept range).
3. **Oracle host**: the same update steps with GT's host at each update.
4. **Chain** at 5 m/s (a 2 x 2 of schedule {oracle, MSNN} x host {GT, ATCNN} at the
   shipped MSNN's mean interval I, the oracle read on the criterion with the smallest gap
   at I): frontier F(I), then oracle-with-GT-host minus F, the schedule (MSNN vs oracle,
   GT host), the host (ATCNN vs GT, oracle schedule) and the interaction; they sum to the
   replayed MS-ATCNN gap, which is checked against the engine's measured gap.
5. **MSNN vs labels**: at every MS-ATCNN update, the MSNN's interval beside the labels of
   all three criteria at dG = 5 % for the same UE and instant, per AP type and speed bin.

Approximation (the only one): a label looks ahead against ATCNN@10ms, not against the
schedule the other UEs actually follow in the oracle run (``paper``: everyone else at
ATCNN@10ms; ``ji2024``/``network``: everyone frozen at t0). The schedule it produces is then
evaluated exactly. GT at every step uses the trial's policy generator once per step, so
GT@D reads those solves (a GT run at D would draw its own).
"""

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from hlwnet_ros.engine.trials import ci95_half_width
from hlwnet_ros.experiments import gap_cdf, gap_runs
from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments.outputs import PlotSpec, claim_row, document
from hlwnet_ros.experiments.runner import ExperimentConfig, Point

NAME = 'gap-decomposition'
TITLE = 'Decomposition of the gap of MS-ATCNN to ATCNN@10ms: frontier, oracle intervals, host'
PLOT = PlotSpec(TITLE, 'mean update interval (ms)', 'gap to ATCNN@10ms (%)', kind='custom')
#: Fixed update intervals of the frontier, ms.
INTERVALS_MS = (10, 50, 100, 200, 300, 450, 700, 1000, 2000)
#: The issue's tolerances dG (the candidates of the ranking).
CANDIDATE_DEGRADATIONS = (0.01, 0.02, 0.05, 0.1)
#: Swept tolerances: the candidates plus three that extend the curves' interval range.
DEGRADATIONS = (0.0, 0.005) + CANDIDATE_DEGRADATIONS + (0.2,)
#: The shipped MSNN criteria.
MSNN_CRITERIA = ('paper', 'ji2024')
#: Speed bins of the MSNN-vs-labels table, m/s (UE speeds are 0.1 .. 10 m/s).
SPEED_EDGES = (0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 10.01)
#: Speed of the chain, m/s.
CHAIN_SPEED = 5.0
#: Most the chain may miss the engine's measured gap, percentage points.
CHAIN_TOLERANCE_PP = 1.0


@dataclass
class Config(ExperimentConfig):
    """gap-cdf's population (``trials`` = runs, the first of gap-cdf's 200 draws)."""

    trials: int = 200
    engine_runs: Optional[int] = None
    """Cross-check the replayed MS-ATCNN against engine runs on the first this many runs
    (None = all; in ``make paper`` they are gap-cdf's own, cached). Where the engine did not
    run every run of a v-bar, the chain's measured gap is the replay's (which the engine
    matches to the last bit wherever both ran)."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized population (seconds)."""
        return cls(trials=4, duration_s=1.0)


def _gap_cfg(cfg: Config) -> gap_cdf.Config:
    return gap_cdf.Config(trials=cfg.trials, seed=cfg.seed, scenario=cfg.scenario,
                          duration_s=cfg.duration_s, policy_options={})


def engine_points(cfg: Config) -> list:
    """MS-ATCNN engine runs of every draw with each shipped MSNN (gap-cdf's own points)."""
    out = []
    for criterion in MSNN_CRITERIA:
        for k, (ues, speed) in enumerate(gap_cdf.draws(_gap_cfg(cfg))):
            if cfg.engine_runs is not None and k >= cfg.engine_runs:
                break
            # the default criterion without the option: the very points of gap-cdf (cached)
            options = {} if criterion == 'paper' else {'msnn_criterion': criterion}
            out.append(Point(criterion, k, cfg.run_config(
                'ms-atcnn', ues=ues, speed_mps=speed, trials=1, seed=cfg.seed + k,
                policy_options=options)))
    return out


# --- the experiment -----------------------------------------------------------------------
def run(cfg: Config, runner) -> dict:
    """Record every run, evaluate every schedule and return the experiment document."""
    from hlwnet_ros.experiments.gap_replay import ORACLE_CRITERIA, check_replayable
    sc = cfg.load_scenario()
    check_replayable(sc)
    jobs = gap_runs.jobs(recorded_runs(cfg), _settings(cfg))
    if len(jobs) > 1:
        _warm_up(next(iter(jobs.values())))
    records = runner.run_jobs(gap_runs.decompose_run, jobs, desc='runs')
    runs = [records[key] for key in jobs]
    engine = runner.run(engine_points(cfg))
    for res in engine:
        rec = runs[int(res.point.x)]
        rec.setdefault('engine', {})[res.point.series] = (
            None if res.skipped else {'mbps': res.mean(),
                                      'interval_s': res.mean_interval_s()})
    speeds = sorted({r['speed_mps'] for r in runs})
    by_speed = {v: [r for r in runs if r['speed_mps'] == v] for v in speeds}
    frontier = {v: _curve(rs, lambda r: r['frontier']) for v, rs in by_speed.items()}
    oracle = {c: {v: _curve(rs, lambda r, c=c: r['oracle'][c]) for v, rs in by_speed.items()}
              for c in ORACLE_CRITERIA}
    msnn = {c: {v: _point(rs, lambda r, c=c: r['msnn'][c]) for v, rs in by_speed.items()}
            for c in MSNN_CRITERIA}
    measured = {c: {v: _engine_gap(rs, c) for v, rs in by_speed.items()} for c in MSNN_CRITERIA}
    ceiling = {v: _ceiling(oracle, frontier[v], v) for v in speeds}
    default = cfg.policy_options.get('msnn_criterion', 'paper')
    chain = {c: _chain(frontier, oracle, msnn[c], measured[c], speeds) for c in MSNN_CRITERIA}
    ranking = _ranking(oracle, runs, speeds)
    bins = {c: _bin_table([r['bins'][c] for r in runs]) for c in MSNN_CRITERIA}
    series = _series(frontier, oracle, msnn, speeds)
    claims = [claim_row(f'ceiling at Table III interval, {v:g} m/s (gap %, best criterion)',
                        None, ceiling[v]['best']) for v in speeds]
    ch = chain[default]
    if ch is not None:
        claims.append(claim_row(f'chain at {ch["speed_mps"]:g} m/s: sum of the parts minus '
                                'the measured gap, absolute (pp)', None, ch['closure_pp'],
                                ('<=', CHAIN_TOLERANCE_PP)))
    fidelity = _fidelity(runs)
    return document(NAME, TITLE, cfg.to_dict(), series, {}, claims,
                    population=_population(runs), intervals_ms=list(INTERVALS_MS),
                    degradations=list(DEGRADATIONS), frontier=_keyed(frontier),
                    oracle={c: _keyed(o) for c, o in oracle.items()},
                    msnn={c: _keyed(m) for c, m in msnn.items()},
                    measured_gap_pct={c: _keyed(m) for c, m in measured.items()},
                    ceiling=_keyed(ceiling), chain=chain, default_msnn=default,
                    ranking=ranking, msnn_vs_labels=bins, engine_fidelity=fidelity,
                    runs=[{k: r[k] for k in ('seed', 'ues', 'speed_mps', 'ideal_mbps')}
                          for r in runs])


def recorded_runs(cfg: Config) -> list:
    """The RunConfig (ATCNN@10ms, one trial, seed + k) of every draw."""
    return [cfg.run_config('atcnn', interval_s=0.01, ues=ues, speed_mps=speed, trials=1,
                           seed=cfg.seed + k)
            for k, (ues, speed) in enumerate(gap_cdf.draws(_gap_cfg(cfg)))]


def _settings(cfg: Config) -> dict:
    return {'intervals_ms': list(INTERVALS_MS), 'degradations': list(DEGRADATIONS),
            'msnn': list(MSNN_CRITERIA), 'speed_edges': list(SPEED_EDGES),
            'options': dict(cfg.policy_options)}


def _warm_up(job) -> None:
    """Map, models and GT kernel in the parent before the workers fork."""
    from hlwnet_ros.engine.world import get_channel
    from hlwnet_ros.experiments.runner import limit_threads
    from hlwnet_ros.policies.game_theory import warm_up
    cfg, _, settings = job
    limit_threads()
    get_channel(cfg.scenario)
    gap_runs.models(cfg, settings)
    warm_up()


def _gaps(runs, arm) -> np.ndarray:
    return np.array([100.0 * (r['ideal_mbps'] - arm(r)) / r['ideal_mbps'] for r in runs])


def _point(runs, get) -> dict:
    """Gap (mean, CI) and pooled mean interval of one schedule, both hosts."""
    count = sum(get(r)['interval_count'] for r in runs)
    out = {'interval_ms': 1000.0 * sum(get(r)['interval_sum_s'] for r in runs) / count
           if count else None, 'runs': len(runs)}
    for host in ('atcnn', 'gt'):
        gaps = _gaps(runs, lambda r: get(r)[f'{host}_mbps'])
        out[f'gap_{host}_pct'] = float(gaps.mean())
        out[f'gap_{host}_ci95'] = ci95_half_width(gaps)
    return out


def _curve(runs, get) -> list:
    """One :func:`_point` per entry of ``get(run)`` (a list over intervals or dG)."""
    return [_point(runs, lambda r, i=i: get(r)[i]) for i in range(len(get(runs[0])))]


def _engine_gap(runs, criterion):
    got = [(r['ideal_mbps'], r['engine'][criterion]) for r in runs
           if r.get('engine', {}).get(criterion)]
    if not got:
        return None
    gaps = [100.0 * (ideal - e['mbps']) / ideal for ideal, e in got]
    return {'gap_pct': float(np.mean(gaps)), 'gap_ci95': ci95_half_width(gaps),
            'interval_ms': 1000.0 * float(np.mean([e['interval_s'] for _, e in got])),
            'runs': len(got), 'of_runs': len(runs)}


def read_curve(curve, interval_ms, host='atcnn'):
    """A curve's gap at ``interval_ms`` (linear between its points; None outside them)."""
    pts = sorted((p['interval_ms'], p[f'gap_{host}_pct']) for p in curve
                 if p['interval_ms'] is not None)
    if not pts or not pts[0][0] <= interval_ms <= pts[-1][0]:
        return None
    xs, ys = zip(*pts)
    return float(np.interp(interval_ms, xs, ys))


def hull_read(points, x):
    """The lower convex hull of ``(interval, gap)`` points read at ``x`` (None outside).

    An optimistic bound: it assumes a schedule that mixes two measured ones across UEs
    lands on the line between them.
    """
    pts = sorted(set(points))
    hull = []
    for p in pts:  # Andrew's monotone chain, lower part
        while len(hull) >= 2 and ((hull[-1][0] - hull[-2][0]) * (p[1] - hull[-2][1])
                                  - (hull[-1][1] - hull[-2][1]) * (p[0] - hull[-2][0])) <= 0:
            hull.pop()
        hull.append(p)
    if not hull or not hull[0][0] <= x <= hull[-1][0]:
        return None
    xs, ys = zip(*hull)
    return float(np.interp(x, xs, ys))


def _table_iii(v):
    return dict(zip(paper.SPEEDS, paper.TABLE_III_MS)).get(int(v)) if v == int(v) else None


def _ceiling(oracle, frontier, v) -> dict:
    """Each oracle curve (and the frontier) read at Table III's interval of ``v``.

    ``best`` is the smallest oracle read (the issue's ceiling); ``best_any`` also counts the
    frontier, itself a (constant) interval model that may beat the oracles there.
    """
    target = _table_iii(v)
    out = {'table_iii_ms': target}
    for c, curves in oracle.items():
        out[c] = None if target is None else read_curve(curves[v], target)
        out[f'{c}_gt_host'] = None if target is None else read_curve(curves[v], target, 'gt')
    out['frontier'] = None if target is None else read_curve(frontier, target)
    points = [(p['interval_ms'], p['gap_atcnn_pct']) for p in frontier] + [
        (p['interval_ms'], p['gap_atcnn_pct']) for curves in oracle.values() for p in curves[v]
        if p['interval_ms'] is not None]
    out['hull'] = None if target is None else hull_read(points, target)
    found = [out[c] for c in oracle if out[c] is not None]
    out['best'] = min(found) if found else None
    both = found + ([out['frontier']] if out['frontier'] is not None else [])
    out['best_any'] = min(both) if both else None
    return out


def _chain(frontier, oracle, msnn, measured, speeds):
    """The 2 x 2 chain at :data:`CHAIN_SPEED` (or the fastest v-bar present)."""
    v = CHAIN_SPEED if CHAIN_SPEED in speeds else max(speeds)
    ms = msnn[v]
    interval = ms['interval_ms']
    f_a = read_curve(frontier[v], interval)
    reads = {c: read_curve(curves[v], interval) for c, curves in oracle.items()}
    usable = {c: g for c, g in reads.items() if g is not None}
    engine = measured[v]
    complete = engine is not None and engine['runs'] == engine['of_runs']
    out = {'speed_mps': v, 'interval_ms': interval, 'oracle_at_interval': reads,
           'measured_gap_pct': engine['gap_pct'] if complete else ms['gap_atcnn_pct'],
           'measured_by': 'engine' if complete else
           f'replay (engine on {engine["runs"] if engine else 0} of {ms["runs"]} runs)',
           'replayed_gap_pct': ms['gap_atcnn_pct']}
    if f_a is None or not usable:
        out['missing'] = 'the frontier or every oracle curve misses the MSNN interval'
        return out
    crit = min(usable, key=usable.get)
    o_a, o_g = usable[crit], read_curve(oracle[crit][v], interval, 'gt')
    m_a, m_g = ms['gap_atcnn_pct'], ms['gap_gt_pct']
    parts = {'a_frontier': f_a, 'a2_oracle_gt_host_vs_frontier': o_g - f_a,
             'b_schedule_msnn_vs_oracle': m_g - o_g, 'c_host_atcnn_vs_gt': o_a - o_g,
             'd_interaction': m_a - m_g - o_a + o_g}
    total = sum(parts.values())
    out.update(oracle_criterion=crit, cells={'oracle_atcnn': o_a, 'oracle_gt': o_g,
                                             'msnn_atcnn': m_a, 'msnn_gt': m_g},
               parts=parts, sum_pct=total,
               schedule_at_atcnn_host=m_a - o_a, host_on_msnn_schedule=m_a - m_g,
               closure_pp=None if out['measured_gap_pct'] is None
               else abs(total - out['measured_gap_pct']))
    return out


def _ranking(oracle, runs, speeds) -> list:
    """Item 8's candidates from the oracle: c = max(interval deviation / 25 %, gap / 5 %)."""
    rows = []
    for c, curves in oracle.items():
        for i, dg in enumerate(DEGRADATIONS):
            if dg not in CANDIDATE_DEGRADATIONS:
                continue
            gaps = _gaps(runs, lambda r: r['oracle'][c][i]['atcnn_mbps'])
            devs = [abs(curves[v][i]['interval_ms'] / _table_iii(v) - 1.0)
                    for v in speeds if _table_iii(v)]
            worst = max(devs) if devs else None
            score = None if worst is None else max(worst / paper.INTERVAL_TOLERANCE,
                                                   float(gaps.mean()) / 5.0)
            rows.append({'criterion': c, 'degradation': dg, 'cap_s': 2.0,
                         'mean_gap_pct': float(gaps.mean()),
                         'worst_interval_deviation': worst, 'c': score,
                         'interval_ms': {f'{v:g}': curves[v][i]['interval_ms']
                                         for v in speeds}})
    return sorted(rows, key=lambda r: math.inf if r['c'] is None else r['c'])


def _bin_table(per_run) -> list:
    """Rows pooled over runs: type, speed bin, n, mean predicted and labels, cap fractions."""
    acc = {}
    for rows in per_run:
        for row in rows:
            key = (row[0], row[1])
            acc[key] = np.add(acc.get(key, 0), row[2:])
    out = []
    for (ap_type, b), v in sorted(acc.items()):
        n = v[0]
        out.append({'type': int(ap_type), 'speed_mps': [SPEED_EDGES[b], SPEED_EDGES[b + 1]],
                    'n': int(n), 'predicted_s': v[1] / n, 'label_paper_s': v[2] / n,
                    'label_ji2024_s': v[3] / n, 'label_network_s': v[4] / n,
                    'at_cap': {'predicted': v[5] / n, 'paper': v[6] / n, 'ji2024': v[7] / n,
                               'network': v[8] / n}})
    return out


def _series(frontier, oracle, msnn, speeds) -> dict:
    """Series blocks (x = mean interval ms, y = gap %) for the CSV."""
    out = {}

    def block(points, host='atcnn'):
        pts = [p for p in points if p['interval_ms'] is not None]
        return {'x': [p['interval_ms'] for p in pts],
                'y': [p[f'gap_{host}_pct'] for p in pts],
                'ci95': [p[f'gap_{host}_ci95'] for p in pts], 'n': [p['runs'] for p in pts]}
    for v in speeds:
        out[f'frontier ATCNN, {v:g} m/s'] = block(frontier[v])
        out[f'frontier GT, {v:g} m/s'] = block(frontier[v], 'gt')
        for c, curves in oracle.items():
            out[f'oracle {c}, {v:g} m/s'] = block(curves[v])
            out[f'oracle {c} (GT host), {v:g} m/s'] = block(curves[v], 'gt')
        for c, points in msnn.items():
            out[f'MS-ATCNN ({c} MSNN), {v:g} m/s'] = block([points[v]])
            out[f'MSNN {c} schedule (GT host), {v:g} m/s'] = block([points[v]], 'gt')
    return out


def _fidelity(runs) -> dict:
    """Largest |engine - replay| MS-ATCNN throughput and interval over the runs."""
    out = {}
    for c in MSNN_CRITERIA:
        diffs = [(abs(r['engine'][c]['mbps'] - r['msnn'][c]['atcnn_mbps']),
                  abs(1000.0 * r['engine'][c]['interval_s'] - 1000.0
                      * r['msnn'][c]['interval_sum_s'] / r['msnn'][c]['interval_count']))
                 for r in runs if r.get('engine', {}).get(c)]
        out[c] = None if not diffs else {'max_abs_mbps': max(d[0] for d in diffs),
                                         'max_abs_interval_ms': max(d[1] for d in diffs),
                                         'runs': len(diffs)}
    return out


def _population(runs) -> dict:
    return {'runs': len(runs), 'seeds': [r['seed'] for r in runs],
            'per_speed': {f'{v:g}': sum(r['speed_mps'] == v for r in runs)
                          for v in sorted({r['speed_mps'] for r in runs})},
            'ues_range': [min(r['ues'] for r in runs), max(r['ues'] for r in runs)]}


def _keyed(per_speed: dict) -> dict:
    return {f'{v:g}': value for v, value in per_speed.items()}


# --- files ------------------------------------------------------------------------------
def write_extra(out_dir, doc: dict) -> list:
    """The figure (one panel per v-bar) and the Markdown with every table; their paths."""
    out_dir = Path(out_dir)
    png, md = out_dir / f'{doc["name"]}.png', out_dir / f'{doc["name"]}.md'
    write_figure(png, doc)
    md.write_text(markdown(doc), encoding='utf-8')
    return [png, md]


#: Colour of each oracle criterion in the figure (GT-host curves: the same, dotted, faint).
_COLOURS = {'paper': 'C0', 'ji2024': 'C1', 'network': 'C4'}


def write_figure(path, doc: dict) -> None:
    """Gap vs mean interval: frontier, oracle curves, MS-ATCNN points, one panel per v."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    speeds = list(doc['frontier'])
    fig, axes = plt.subplots(1, max(1, len(speeds)), figsize=(3.2 * max(1, len(speeds)), 3.8),
                             sharey=True, squeeze=False)
    for ax, v in zip(axes[0], speeds):
        pts = doc['frontier'][v]
        ax.plot([p['interval_ms'] for p in pts], [p['gap_atcnn_pct'] for p in pts], 'k-o',
                markersize=3, label='frontier (ATCNN@T)')
        for c, colour in _COLOURS.items():
            curve = sorted((p['interval_ms'], p['gap_atcnn_pct'], p['gap_gt_pct'])
                           for p in doc['oracle'][c][v] if p['interval_ms'] is not None)
            if curve:
                x, ya, yg = zip(*curve)
                ax.plot(x, ya, '--', color=colour, marker='.', label=f'oracle {c}')
                ax.plot(x, yg, ':', color=colour, marker='x', markersize=3, alpha=0.45,
                        label=f'oracle {c}, GT host')
        for c, marker in (('paper', 'o'), ('ji2024', 's')):
            p = doc['msnn'][c][v]
            ax.plot(p['interval_ms'], p['gap_atcnn_pct'], marker, color='C3', markersize=7,
                    label=f'MS-ATCNN ({c} MSNN)')
            ax.plot(p['interval_ms'], p['gap_gt_pct'], marker, color='C3', markersize=7,
                    markerfacecolor='none', label=f'{c} MSNN schedule, GT host')
        target = doc['ceiling'][v]['table_iii_ms']
        if target:
            ax.axvline(target, color='grey', linewidth=0.8, label='Table III')
        ax.axhline(0.0, color='grey', linewidth=0.5)
        ax.set_xscale('log')
        ax.set_title(f'v = {v} m/s', fontsize=9)
        ax.set_xlabel('mean update interval (ms)', fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel('gap to ATCNN@10ms (%)')
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=6, loc='lower center', ncol=6)
    fig.suptitle(doc['title'], fontsize=9)
    fig.tight_layout(rect=(0, 0.16, 1, 0.95))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _f(value, digits: int = 1) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def markdown(doc: dict) -> str:
    """Every table of the document, with what each number means."""
    pop = doc['population']
    speeds = list(doc['frontier'])
    lines = [f'# {doc["name"]}: {doc["title"]}', '',
             f'Population: {pop["runs"]} runs of gap-cdf\'s draws (seeds {pop["seeds"][0]}..'
             f'{pop["seeds"][-1]}, N_u {pop["ues_range"][0]}..{pop["ues_range"][1]}, runs per '
             f'v: {pop["per_speed"]}), {doc["config"]["duration_s"]:g} s each. Gaps are per '
             'run against ATCNN@10ms on the same trace, mean over the runs of each v; '
             'intervals are pooled over updates.', '']
    lines += ['## Frontier: ATCNN (and GT) at a fixed interval', '',
              '| v (m/s) | ' + ' | '.join(f'{ms} ms' for ms in doc['intervals_ms']) + ' |',
              '|---|' + '---|' * len(doc['intervals_ms'])]
    for v in speeds:
        lines.append(f'| {v} | ' + ' | '.join(
            f'{_f(p["gap_atcnn_pct"])} ({_f(p["gap_gt_pct"])})' for p in doc['frontier'][v])
            + ' |')
    lines += ['', 'Gap % with ATCNN hosts (with GT hosts in brackets).', '',
              '## Oracle intervals', '',
              'Mean interval ms / gap % (ATCNN host) / gap % (GT host, same updates) per '
              'criterion and dG; dG 0, 0.5 % and 20 % only extend the curves.', '',
              '| criterion | dG | ' + ' | '.join(f'{v} m/s' for v in speeds) + ' |',
              '|---|---|' + '---|' * len(speeds)]
    for c, curves in doc['oracle'].items():
        for i, dg in enumerate(doc['degradations']):
            cells = [f'{_f(curves[v][i]["interval_ms"], 0)} / '
                     f'{_f(curves[v][i]["gap_atcnn_pct"])} / {_f(curves[v][i]["gap_gt_pct"])}'
                     for v in speeds]
            lines.append(f'| {c} | {100 * dg:g} % | ' + ' | '.join(cells) + ' |')
    lines += ['', '## Ceiling at Table III\'s intervals', '',
              'Each oracle curve read at Table III\'s mean interval (linear; - = outside the '
              'swept range); frontier = ATCNN at that fixed interval; hull = the lower convex '
              'hull of every frontier and oracle point there (optimistic: it assumes mixing two '
              'schedules across UEs lands on the line between them).', '',
              '| v (m/s) | Table III ms | paper | ji2024 | network | best (ceiling) | best, GT '
              'host | frontier | hull (optimistic) |', '|---|---|---|---|---|---|---|---|---|']
    for v in speeds:
        ce = doc['ceiling'][v]
        gt = [ce[f'{c}_gt_host'] for c in doc['oracle'] if ce.get(f'{c}_gt_host') is not None]
        lines.append(f'| {v} | {ce["table_iii_ms"] or "-"} | {_f(ce["paper"])} | '
                     f'{_f(ce["ji2024"])} | {_f(ce["network"])} | {_f(ce["best"])} | '
                     f'{_f(min(gt) if gt else None)} | {_f(ce["frontier"])} | '
                     f'{_f(ce["hull"])} |')
    lines += ['', '## MS-ATCNN with the shipped MSNNs', '',
              '| MSNN | v (m/s) | interval ms | gap % (replay) | gap % (engine) | gap % with '
              'GT host |', '|---|---|---|---|---|---|']
    for c, points in doc['msnn'].items():
        for v in speeds:
            p, m = points[v], doc['measured_gap_pct'][c][v]
            engine = '-' if not m else (f'{_f(m["gap_pct"])}' + (
                '' if m['runs'] == m['of_runs'] else f' ({m["runs"]} runs)'))
            lines.append(f'| {c} | {v} | {_f(p["interval_ms"], 0)} | {_f(p["gap_atcnn_pct"])}'
                         f' | {engine} | {_f(p["gap_gt_pct"])} |')
    fid = doc.get('engine_fidelity', {})
    lines += ['', 'Replay vs engine, largest difference over the runs: ' + '; '.join(
        f'{c}: {_f(f["max_abs_mbps"], 6)} Mbps, {_f(f["max_abs_interval_ms"], 6)} ms'
        for c, f in fid.items() if f) + '.', '']
    lines += _chain_md(doc)
    lines += _bins_md(doc)
    lines += _ranking_md(doc)
    lines += ['## How it is computed', '', METHOD, '']
    return '\n'.join(lines).rstrip() + '\n'


#: The method note of the Markdown (what is exact and what is approximated).
METHOD = (
    'Each run is recorded once (world, ATCNN@10ms hosts and GT hosts at every step, 2.01 s '
    'past the end) and every schedule is evaluated on that recording with equal time '
    'shares; ATCNN@T evaluated this way equals the engine to the last bit, and so does '
    'MS-ATCNN wherever ATCNN\'s batched pass (the replay\'s) and its one-target pass (the '
    'engine\'s MS-ATCNN) pick the same host (tests check both; the table above shows the '
    'largest difference on these runs). The oracle gives '
    'a UE, at each of its updates, its label at that instant: the longest T <= 2 s (10 ms '
    'grid, rule max) for which holding ATCNN\'s host keeps it within dG. The one '
    'approximation: a label looks ahead against ATCNN@10ms, not against what the other UEs '
    'do in the oracle run itself (paper: everyone else at ATCNN@10ms; ji2024 and network: '
    'everyone frozen at t0); the schedule it yields is then evaluated exactly. The oracle '
    'host keeps those update steps and takes GT\'s host (GT solved on each step\'s snapshot '
    'with the trial\'s policy generator) instead of ATCNN\'s. The chain is a 2 x 2 of '
    'schedule {oracle, MSNN} x host {GT, ATCNN} at the MSNN\'s mean interval, the oracle '
    'cells read on the criterion with the smallest gap there: (a) + (a2) is the oracle with '
    'GT hosts, (b) the MSNN schedule against it with GT hosts, (c) ATCNN against GT on the '
    'oracle schedule, (d) the rest (b and c measured at the other level differ from these by '
    'd). The sum is the replayed MS-ATCNN gap; the measured gap is the engine\'s.')


def _chain_md(doc) -> list:
    lines = ['## The chain', '']
    for c, ch in doc['chain'].items():
        if ch is None:
            continue
        head = (f'{c} MSNN at {ch["speed_mps"]:g} m/s, mean interval '
                f'{_f(ch["interval_ms"], 0)} ms; measured gap ({ch["measured_by"]}) '
                f'{_f(ch["measured_gap_pct"], 2)} %, replayed {_f(ch["replayed_gap_pct"], 2)} %')
        if 'parts' not in ch:
            lines += [f'- {head}: {ch.get("missing")}', '']
            continue
        p = ch['parts']
        lines += [f'**{head}** (oracle read on criterion `{ch["oracle_criterion"]}`)', '',
                  '| part | pp |', '|---|---|',
                  f'| (a) frontier: ATCNN at the fixed interval | {_f(p["a_frontier"], 2)} |',
                  f'| (a2) oracle schedule with GT host vs the frontier | '
                  f'{_f(p["a2_oracle_gt_host_vs_frontier"], 2)} |',
                  f'| (b) schedule: MSNN vs oracle (GT host) | '
                  f'{_f(p["b_schedule_msnn_vs_oracle"], 2)} |',
                  f'| (c) host: ATCNN vs GT (oracle schedule) | '
                  f'{_f(p["c_host_atcnn_vs_gt"], 2)} |',
                  f'| (d) interaction | {_f(p["d_interaction"], 2)} |',
                  f'| sum | {_f(ch["sum_pct"], 2)} |',
                  f'| measured gap | {_f(ch["measured_gap_pct"], 2)} |', '',
                  f'Read at the other level: schedule with ATCNN host (b + d) '
                  f'{_f(ch["schedule_at_atcnn_host"], 2)} pp, host on the MSNN schedule (c + d)'
                  f' {_f(ch["host_on_msnn_schedule"], 2)} pp; |sum - measured| = '
                  f'{_f(ch["closure_pp"], 2)} pp.', '']
    return lines


def _bins_md(doc) -> list:
    lines = ['## The MSNNs against their labels', '',
             'At every MS-ATCNN update: the MSNN\'s interval and the labels (dG = 5 %, 2 s cap)'
             ' of the same UE at the same instant by each criterion; mean s (fraction at the '
             '2 s cap).', '']
    for c, rows in doc['msnn_vs_labels'].items():
        lines += [f'**{c} MSNN** (its own labels: `{c}`)', '',
                  '| type | speed m/s | n | MSNN | paper label | ji2024 label | network label |',
                  '|---|---|---|---|---|---|---|']
        for r in rows:
            cap = r['at_cap']
            lines.append(
                f'| {r["type"]} | {r["speed_mps"][0]:g}-{r["speed_mps"][1]:g} | {r["n"]} | '
                f'{_f(r["predicted_s"], 2)} ({_f(cap["predicted"], 2)}) | '
                f'{_f(r["label_paper_s"], 2)} ({_f(cap["paper"], 2)}) | '
                f'{_f(r["label_ji2024_s"], 2)} ({_f(cap["ji2024"], 2)}) | '
                f'{_f(r["label_network_s"], 2)} ({_f(cap["network"], 2)}) |')
        lines.append('')
    return lines


def _ranking_md(doc) -> list:
    lines = ['## Candidates ranked by the oracle (issue item 8)', '',
             'c = max(largest |interval / Table III - 1| / 25 %, mean gap / 5 %) of the oracle'
             ' itself (a perfect MSNN of those labels); c <= 1 meets both gates. The 2 s cap '
             'only (no uncapped variant was run).', '',
             '| rank | criterion | dG | mean gap % | worst interval deviation | c |',
             '|---|---|---|---|---|---|']
    for i, r in enumerate(doc['ranking'], 1):
        lines.append(f'| {i} | {r["criterion"]} | {100 * r["degradation"]:g} % | '
                     f'{_f(r["mean_gap_pct"], 2)} | {_f(r["worst_interval_deviation"], 2)} | '
                     f'{_f(r["c"], 2)} |')
    return lines + ['']
