"""The worker job of ``gap-decomposition``: record one run, evaluate every schedule on it.

:func:`decompose_run` is what the runner's workers execute (one job per run, cached like a
trial); :func:`jobs` keys each job by the run's trial key (configuration, seed, engine code
and ATCNN file), the MSNN files, the settings and the source of this module and of
:mod:`.gap_replay`, so editing the aggregation or the report reuses the cached runs.
"""

import hashlib
import json
import time
from pathlib import Path

import numpy as np

#: Label tolerance of the shipped MSNNs (the MSNN-vs-labels rows use it).
LABEL_DEGRADATION = 0.05
#: An interval at the 2 s cap (float slack).
_CAP_S = 2.0 - 1e-9


def jobs(runs: list, settings: dict) -> dict:
    """``{cache key: (run config, seed, settings)}`` of the runs (RunConfigs, one trial each).

    ``settings``: ``intervals_ms``, ``degradations`` (must hold :data:`LABEL_DEGRADATION`),
    ``msnn`` (criteria), ``speed_edges`` and the policy ``options``.
    """
    from hlwnet_ros.experiments.cache import models_digest, trial_key
    if LABEL_DEGRADATION not in settings['degradations']:
        raise ValueError(f'the degradations must include {LABEL_DEGRADATION}')
    options = settings['options']
    models = [models_digest('ms-atcnn', {**options, 'msnn_criterion': c}, run.scenario.name)
              for c in settings['msnn'] for run in runs[:1]]
    out = {}
    for run in runs:
        payload = {'trial': trial_key(run, run.seed), 'replay': source_digest(),
                   'settings': settings, 'models': models}
        key = hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()
        out[key] = (run, run.seed, settings)
    return out


def source_digest() -> str:
    """SHA-256 of this module and :mod:`.gap_replay` (what a job's numbers depend on)."""
    sha = hashlib.sha256()
    for name in ('gap_replay.py', 'gap_runs.py'):
        sha.update((Path(__file__).parent / name).read_bytes())
    return sha.hexdigest()


def decompose_run(job: tuple) -> dict:
    """Record one run and evaluate every schedule on it; a JSON-safe record.

    Returns ``ideal_mbps`` (ATCNN@10ms), ``gt_10ms_mbps``, ``frontier`` (one entry per
    interval), ``oracle`` (per criterion, one entry per dG; the 2 s cap), ``oracle_uncapped``
    (the same without the cap: T up to the run's length), ``msnn`` (per criterion) and
    ``bins`` (MSNN vs labels rows, :func:`label_rows`); every entry holds the network
    throughput with ATCNN and with GT hosts and the booked intervals' sum and count.
    """
    from hlwnet_ros.experiments import gap_replay as replay
    from hlwnet_ros.experiments.runner import limit_threads
    from hlwnet_ros.physics.geometry import ap_positions, ap_types
    cfg, seed, settings = job
    limit_threads()
    start = time.process_time()
    atcnn, msnns = models(cfg, settings)
    uncapped = replay.uncapped_window(cfg.n_steps)
    trace = replay.record_trace(cfg, seed, atcnn, lookahead=uncapped + 1)
    n_run, n_ues = trace.n_run, trace.n_ues
    rec = {'seed': seed, 'ues': cfg.ues, 'speed_mps': cfg.speed_mps,
           'ideal_mbps': replay.network_mbps(trace, trace.atcnn),
           'gt_10ms_mbps': replay.network_mbps(trace, trace.gt)}

    def evaluate(schedule):
        out = {'interval_sum_s': float(schedule.intervals.sum() * trace.step_s),
               'interval_count': int(schedule.intervals.size)}
        for name, series in (('atcnn', trace.atcnn), ('gt', trace.gt)):
            hosts = schedule.hosts(series, n_run)
            out[f'{name}_mbps'] = replay.network_mbps(trace, hosts)
            out[f'{name}_handovers'] = int(np.count_nonzero(hosts[1:] != hosts[:-1]))
        return out

    rec['frontier'] = [evaluate(replay.fixed_schedule(
        n_run, n_ues, max(1, int(round(ms / 1000.0 / trace.step_s)))))
        for ms in settings['intervals_ms']]
    labels5 = {}
    rec['oracle'], rec['oracle_uncapped'] = {}, {}
    for criterion in replay.ORACLE_CRITERIA:
        labels = replay.oracle_labels_windows(trace, criterion, settings['degradations'],
                                              (replay.WINDOW, uncapped))
        labels5[criterion] = labels[replay.WINDOW][LABEL_DEGRADATION]
        for name, window in (('oracle', replay.WINDOW), ('oracle_uncapped', uncapped)):
            rec[name][criterion] = [evaluate(replay.label_schedule(labels[window][dg]))
                                    for dg in settings['degradations']]
    ap_xy, types = ap_positions(cfg.scenario)[:, :2], ap_types(cfg.scenario)
    rec['msnn'], rec['bins'] = {}, {}
    for criterion, msnn in msnns.items():
        schedule, predicted = replay.msnn_schedule(trace, msnn, ap_xy, types)
        rec['msnn'][criterion] = evaluate(schedule)
        rec['bins'][criterion] = label_rows(trace, schedule, predicted, labels5, types,
                                            settings['speed_edges'])
    rec['cpu_s'] = time.process_time() - start
    return rec


_MODELS = {}


def models(cfg, settings) -> tuple:
    """ATCNN (batched, as the ``atcnn`` policy) and the MSNN sets, loaded once per process."""
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    from hlwnet_ros.policies.ms_atcnn import _load_msnn
    options = settings['options']
    key = (cfg.scenario.physics_hash(), json.dumps(options, sort_keys=True))
    if key not in _MODELS:
        atcnn = AtcnnModel.load(options.get('atcnn_model'), cfg.scenario)
        msnns = {c: _load_msnn(c, options.get('msnn_models'), cfg.scenario)
                 for c in settings['msnn']}
        _MODELS[key] = (atcnn, msnns)
    return _MODELS[key]


def label_rows(trace, schedule, predicted, labels5, types, edges) -> list:
    """MSNN vs labels at the MSNN's updates, per AP type (of the host) and speed bin.

    Rows ``[type, bin, n, sum MSNN s, sum label s (paper, ji2024, network), then the count
    of each of those four at the 2 s cap]``.
    """
    t, k = schedule.steps, schedule.ues
    host = trace.atcnn[t, k]
    speed = np.hypot(trace.velocities[t, k, 0], trace.velocities[t, k, 1])
    sbin = np.clip(np.searchsorted(edges, speed, side='right') - 1, 0, len(edges) - 2)
    values = [predicted] + [labels5[c][t, k] * trace.step_s
                            for c in ('paper', 'ji2024', 'network')]
    rows = []
    for ap_type in range(1, 5):
        for b in range(len(edges) - 1):
            mask = (types[host] == ap_type) & (sbin == b)
            if mask.any():
                rows.append([ap_type, b, int(mask.sum())]
                            + [float(v[mask].sum()) for v in values]
                            + [int((v[mask] >= _CAP_S).sum()) for v in values])
    return rows
