"""Many trials of one run: a process pool over all cores, and the JSON of ``hlwnet simulate``.

Trial ``k`` uses seed ``cfg.seed + k``. Each trial is deterministic given its seed, so the
pool gives exactly the serial results (except the measured decision runtimes, and with
``--runtime-lag measured`` the lags). The parent warms the caches (SINR map, numba
compilation) with a two-step trial before forking the workers.
"""

import multiprocessing
import os
import subprocess
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import List, Optional

import numpy as np

import hlwnet_ros
from hlwnet_ros.engine.metrics import TrialResult, runtime_summary
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.simulation import run_trial


def trial_seeds(cfg: RunConfig) -> List[int]:
    """The seeds of the trials of ``cfg``: ``seed, seed + 1, ..., seed + trials - 1``."""
    return [cfg.seed + k for k in range(cfg.trials)]


def _run_one(args) -> tuple:
    index, cfg, seed, trace = args
    return index, run_trial(cfg, seed, trace=trace)


def _warm_up(cfg: RunConfig) -> None:
    """Build/load the SINR map and compile the policy once, before the workers fork."""
    short = cfg.replace(duration_s=2 * cfg.scenario.step_s, trials=1)
    run_trial(short, cfg.seed)


def _pool_context():
    # fork shares the warm in-memory caches (map, compiled functions) with the workers
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context('fork' if 'fork' in methods else None)


def run_trials(cfg: RunConfig, trace: bool = False, progress: bool = False,
               workers: Optional[int] = None) -> List[TrialResult]:
    """Run every trial of ``cfg``; results in seed order.

    Args:
        cfg: the run configuration.
        trace: keep per-step arrays in each result.
        progress: show a tqdm progress bar (on stderr).
        workers: processes to use; default ``os.cpu_count()``; 1 runs serially in-process.
    """
    seeds = trial_seeds(cfg)
    workers = min(workers or os.cpu_count() or 1, len(seeds))
    jobs = [(k, cfg, seed, trace) for k, seed in enumerate(seeds)]
    if workers <= 1:
        return [_run_one(job)[1] for job in _progress(jobs, len(jobs), progress)]
    _warm_up(cfg)
    results = [None] * len(seeds)
    with ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context()) as pool:
        # submit first: the workers fork before the progress bar starts its thread
        futures = [pool.submit(_run_one, job) for job in jobs]
        for future in _progress(as_completed(futures), len(jobs), progress):
            index, result = future.result()
            results[index] = result
    return results


def _progress(iterable, total: int, enabled: bool):
    from tqdm import tqdm
    return tqdm(iterable, total=total, desc='trials', unit='trial', disable=not enabled)


def ci95_half_width(values) -> Optional[float]:
    """Half-width of the 95 % Student-t confidence interval of the mean (None for one value)."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return None
    from scipy.special import stdtrit  # Student-t quantile; far lighter than scipy.stats
    return float(stdtrit(values.size - 1, 0.975) * values.std(ddof=1) / np.sqrt(values.size))


def code_version() -> dict:
    """The package version and, when run from a git checkout, its commit and dirty flag."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(hlwnet_ros.__file__)))
    out = {'package': hlwnet_ros.__version__, 'git_commit': None, 'git_dirty': None}
    try:
        commit = subprocess.run(['git', '-C', root, 'rev-parse', 'HEAD'], capture_output=True,
                                text=True, timeout=5)
        if commit.returncode == 0:
            out['git_commit'] = commit.stdout.strip()
            status = subprocess.run(['git', '-C', root, 'status', '--porcelain', '-uno'],
                                    capture_output=True, text=True, timeout=5)
            out['git_dirty'] = bool(status.stdout.strip()) if status.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def summarize(cfg: RunConfig, results: List[TrialResult]) -> dict:
    """The JSON document of ``hlwnet simulate``: means over trials plus per-trial scalars."""
    thr = [r.throughput_mbps for r in results]
    count = sum(r.interval_count for r in results)
    runtimes = np.concatenate([r.decision_runtimes_s for r in results])
    hho = float(np.mean([r.hho for r in results]))
    vho = float(np.mean([r.vho for r in results]))
    config = cfg.to_dict()
    config['seeds'] = trial_seeds(cfg)
    config['version'] = code_version()
    return {
        'throughput_mbps': float(np.mean(thr)),
        'throughput_ci95_mbps': ci95_half_width(thr),
        'per_ue_throughput_mbps': np.mean([r.per_ue_throughput_mbps for r in results],
                                          axis=0).tolist(),
        'satisfaction': float(np.mean([r.satisfaction for r in results])),
        'handovers': {'hho': hho, 'vho': vho, 'total': hho + vho},
        'handovers_per_ue_per_s': _mean(r.handovers_per_ue_per_s for r in results),
        'lb_executions_per_ue': _mean(r.lb_executions_per_ue for r in results),
        'lb_executions_per_ue_per_s': _mean(r.lb_executions_per_ue_per_s for r in results),
        'mean_update_interval_s': (sum(r.interval_sum_s for r in results) / count
                                   if count else None),
        'decision_runtime_s': runtime_summary(runtimes),
        'trials': [r.scalars() for r in results],
        'config': config,
    }


def _mean(values) -> float:
    return float(np.mean(list(values)))


def simulate(cfg: RunConfig, progress: bool = False, workers: Optional[int] = None,
             trace_path: Optional[str] = None) -> dict:
    """Run every trial of ``cfg`` and return the ``hlwnet simulate`` JSON document.

    Args:
        cfg: the run configuration.
        progress: show a progress bar.
        workers: processes (default all cores).
        trace_path: also write the per-step trace (``.npz``) there.
    """
    results = run_trials(cfg, trace=trace_path is not None, progress=progress, workers=workers)
    if trace_path is not None:
        from hlwnet_ros.engine.trace import write_trace
        write_trace(trace_path, cfg, results)
    return summarize(cfg, results)
