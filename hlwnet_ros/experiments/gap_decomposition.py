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
   ``network``, dG in :data:`DEGRADATIONS`, T up to the 2 s cap; and *uncapped*, T up to
   the run's length); the **ceiling** is each criterion's capped (interval, gap) curve read
   at Table III's interval (linear in the interval, only inside the swept range).
3. **Oracle host**: the same update steps with GT's host at each update.
4. **Chain** at 5 m/s (a 2 x 2 of schedule {oracle, MSNN} x host {GT, ATCNN} at the
   shipped MSNN's mean interval I, the oracle read on the criterion with the smallest gap
   at I): frontier F(I), then oracle-with-GT-host minus F, the schedule (MSNN vs oracle,
   GT host), the host (ATCNN vs GT, oracle schedule) and the interaction; they sum to the
   replayed MS-ATCNN gap, which is checked against the engine's measured gap.
5. **MSNN vs labels**: at every MS-ATCNN update, the MSNN's interval beside the labels of
   all three criteria at dG = 5 % for the same UE and instant, per AP type and speed bin.
6. **Ranking** (issue 13, item 8): every criterion x candidate dG x {2 s cap, none} by
   c = max(worst |interval / Table III - 1| / 25 %, mean gap / 5 %) of the oracle itself.

The report (figure and Markdown) is :mod:`.gap_report`.

Approximation (the only one): a label looks ahead against ATCNN@10ms, not against the
schedule the other UEs actually follow in the oracle run (``paper``: everyone else at
ATCNN@10ms; ``ji2024``/``network``: everyone frozen at t0). The schedule it produces is then
evaluated exactly. GT at every step uses the trial's policy generator once per step, so
GT@D reads those solves (a GT run at D would draw its own).
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from hlwnet_ros.engine.trials import ci95_half_width
from hlwnet_ros.experiments import gap_cdf, gap_runs
from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments.gap_report import write_extra  # noqa: F401 (the CLI's hook)
from hlwnet_ros.experiments.outputs import PlotSpec, claim_row, document
from hlwnet_ros.experiments.runner import ExperimentConfig, Point
from hlwnet_ros.learning.msnn_labels import DEFAULT_CRITERION

NAME = 'gap-decomposition'
TITLE = 'Decomposition of the gap of MS-ATCNN to ATCNN@10ms: frontier, oracle intervals, host'
PLOT = PlotSpec(TITLE, 'mean update interval (ms)', 'gap to ATCNN@10ms (%)', kind='custom')
#: Fixed update intervals of the frontier, ms.
INTERVALS_MS = (10, 50, 100, 200, 300, 450, 700, 1000, 2000)
#: The issue's tolerances dG (the candidates of the ranking).
CANDIDATE_DEGRADATIONS = (0.01, 0.02, 0.05, 0.1)
#: Swept tolerances: the candidates plus five that extend the curves' interval range (the
#: ji2024 MSNN's mean interval lies above its own oracle's at dG 10 %; the chain reads the
#: oracle there).
DEGRADATIONS = (0.0, 0.005) + CANDIDATE_DEGRADATIONS + (0.2, 0.3, 0.5)
#: The shipped MSNN criteria.
MSNN_CRITERIA = ('paper', 'ji2024')
#: Speed bins of the MSNN-vs-labels table, m/s (UE speeds are 0.1 .. 10 m/s).
SPEED_EDGES = (0.0, 1.0, 2.0, 3.0, 4.0, 6.0, 10.01)
#: Speed of the chain, m/s.
CHAIN_SPEED = 5.0
#: Most the chain may miss the engine's measured gap, percentage points.
CHAIN_TOLERANCE_PP = 1.0
#: The label cap of the paper (the capped oracle's), seconds.
CAP_S = 2.0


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
            options = {} if criterion == DEFAULT_CRITERION else {'msnn_criterion': criterion}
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
    oracle, uncapped = ({c: {v: _curve(rs, lambda r, c=c, k=key: r[k][c])
                             for v, rs in by_speed.items()} for c in ORACLE_CRITERIA}
                        for key in ('oracle', 'oracle_uncapped'))
    msnn = {c: {v: _point(rs, lambda r, c=c: r['msnn'][c]) for v, rs in by_speed.items()}
            for c in MSNN_CRITERIA}
    measured = {c: {v: _engine_gap(rs, c) for v, rs in by_speed.items()} for c in MSNN_CRITERIA}
    ceiling = {v: _ceiling(oracle, frontier[v], v) for v in speeds}
    default = cfg.policy_options.get('msnn_criterion', DEFAULT_CRITERION)
    chain = {c: _chain(frontier, oracle, msnn[c], measured[c], speeds) for c in MSNN_CRITERIA}
    ranking = sorted(_ranking(oracle, runs, speeds, 'oracle', CAP_S)
                     + _ranking(uncapped, runs, speeds, 'oracle_uncapped', None),
                     key=lambda r: math.inf if r['c'] is None else r['c'])
    bins = {c: _bin_table([r['bins'][c] for r in runs]) for c in MSNN_CRITERIA}
    series = _series(frontier, oracle, msnn, speeds)
    claims = [claim_row(f'ceiling at Table III interval, {v:g} m/s (gap %, best criterion)',
                        None, ceiling[v]['best']) for v in speeds]
    ch = chain[default]
    if ch is not None:
        claims.append(claim_row(f'chain at {ch["speed_mps"]:g} m/s: sum of the parts minus '
                                'the measured gap, absolute (pp)', None, ch.get('closure_pp'),
                                ('<=', CHAIN_TOLERANCE_PP)))
    fidelity = _fidelity(runs)
    return document(NAME, TITLE, cfg.to_dict(), series, {}, claims,
                    population=_population(runs), intervals_ms=list(INTERVALS_MS),
                    degradations=list(DEGRADATIONS), frontier=_keyed(frontier),
                    oracle={c: _keyed(o) for c, o in oracle.items()},
                    oracle_uncapped={c: _keyed(o) for c, o in uncapped.items()},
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


def _ranking(oracle, runs, speeds, key, cap_s) -> list:
    """Item 8's candidates from the oracle: c = max(interval deviation / 25 %, gap / 5 %).

    ``key`` names the runs' oracle block (``oracle`` or ``oracle_uncapped``), ``cap_s`` its
    cap (None: uncapped).
    """
    rows = []
    for c, curves in oracle.items():
        for i, dg in enumerate(DEGRADATIONS):
            if dg not in CANDIDATE_DEGRADATIONS:
                continue
            gaps = _gaps(runs, lambda r: r[key][c][i]['atcnn_mbps'])
            devs = [abs(curves[v][i]['interval_ms'] / _table_iii(v) - 1.0)
                    for v in speeds if _table_iii(v)]
            worst = max(devs) if devs else None
            score = None if worst is None else max(worst / paper.INTERVAL_TOLERANCE,
                                                   float(gaps.mean()) / 5.0)
            rows.append({'criterion': c, 'degradation': dg, 'cap_s': cap_s,
                         'mean_gap_pct': float(gaps.mean()),
                         'worst_interval_deviation': worst, 'c': score,
                         'interval_ms': {f'{v:g}': curves[v][i]['interval_ms']
                                         for v in speeds}})
    return rows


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
