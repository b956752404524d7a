"""The Monte Carlo runner: (series, x, RunConfig) points -> per-trial records, cached.

An experiment lists :class:`Point` objects; :meth:`Runner.run` expands each into its trials
(trial ``k`` of a point runs seed ``cfg.seed + k``, exactly as ``hlwnet simulate``), answers
what it can from the :class:`~hlwnet_ros.experiments.cache.TrialCache`, and fans the rest
out over

* a local process pool (default; ``fork``, so the warm SINR map and compiled kernels are
  shared), or
* a Dask distributed cluster when ``scheduler='tcp://HOST:PORT'`` is given (every worker
  needs this package installed; it runs the same :func:`run_job`).

Each trial is deterministic given its seed, so both paths give the same numbers (runtimes
and ``--runtime-lag measured`` aside). Records are written to the cache as they arrive, so
an interrupted sweep resumes where it stopped. Identical trials requested by several points
(or experiments) run once. BLAS and numba run one thread per worker: the workers already
fill the cores, and oversubscribed BLAS made ATCNN 50x slower on two cores.
"""

import dataclasses
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import ConfigError, ModelFileError
from hlwnet_ros.experiments.cache import MODEL_FREE_POLICIES, TrialCache, trial_key

#: Registry lines this package needs (added here until ``policies/registry.py`` has them).
EXTRA_POLICIES = {
    'atcnn': ('hlwnet_ros.policies.atcnn:AtcnnPolicy',
              'ATCNN: the trained target-condition network decides every UE every --interval'),
    'ms-atcnn': ('hlwnet_ros.policies.ms_atcnn:MsAtcnnPolicy',
                 'MS-ATCNN (paper Alg. 1): per UE, ATCNN picks the host and the MSNN of its '
                 'AP type the next update interval'),
    'atcnn-lr': ('hlwnet_ros.policies.atcnn_lr:AtcnnLrPolicy',
                 'ATCNN@LR: ATCNN hosts, each UE\'s interval linear in its speed '
                 '(1 m/s -> 2 s, 10 m/s -> 0.01 s)'),
    'rnn-atcnn': ('hlwnet_ros.policies.rnn_atcnn:RnnAtcnnPolicy',
                  'RNN-ATCNN: ATCNN hosts, intervals from one RNN over the UE\'s last 10 steps'),
}


def ensure_policies() -> None:
    """Register :data:`EXTRA_POLICIES` that the registry does not list yet (idempotent)."""
    from hlwnet_ros.policies import registry
    for name, entry in EXTRA_POLICIES.items():
        registry.POLICIES.setdefault(name, entry)


@dataclass
class ExperimentConfig:
    """Settings every experiment shares; each experiment subclasses it with its sweep."""

    trials: int = 50
    """Trials per point (trial k uses seed + k)."""
    seed: int = 0
    """Seed of trial 0 of every point: all methods see the same UE traces (paired runs)."""
    scenario: str = 'ji2024'
    """Scenario preset or YAML file."""
    duration_s: float = 10.0
    """Simulated time per trial, seconds."""
    handover_cost: bool = False
    """Turn on the handover interruption model (200 ms HHO / 500 ms VHO, off in the paper)."""
    policy_options: dict = field(default_factory=dict)
    """Options for the learned policies (``msnn_criterion=ji2024``, ``atcnn_model=FILE``;
    see :func:`options_for`)."""

    def load_scenario(self):
        """The :class:`~hlwnet_ros.scenario.Scenario` of this experiment."""
        from hlwnet_ros.scenario import load_scenario
        overrides = {'handover_interruption': True} if self.handover_cost else None
        return load_scenario(self.scenario, overrides)

    def run_config(self, policy: str, **fields) -> RunConfig:
        """A :class:`RunConfig` with this experiment's trials, seed, duration and scenario."""
        ensure_policies()
        base = dict(policy=policy, trials=self.trials, seed=self.seed,
                    duration_s=self.duration_s, scenario=self.load_scenario())
        base.update(fields)
        shared = options_for(policy, self.policy_options)
        if shared:
            base['policy_options'] = {**shared, **fields.get('policy_options', {})}
        return RunConfig(**base)

    def to_dict(self) -> dict:
        """JSON-safe form (tuples as lists)."""
        return {k: list(v) if isinstance(v, tuple) else v
                for k, v in dataclasses.asdict(self).items()}


#: Option-name prefixes that concern one policy only (others go to every learned policy).
OPTION_OWNERS = {'msnn_': 'ms-atcnn', 'rnn_': 'rnn-atcnn'}


def options_for(policy: str, options: dict) -> dict:
    """The experiment-wide ``options`` that ``policy`` reads.

    ``msnn_*`` go to ``ms-atcnn`` only and ``rnn_*`` to ``rnn-atcnn`` only, so a variant
    with other MSNNs still shares its ATCNN and GT trials through the cache; the rest
    (e.g. ``atcnn_model``) go to every learned policy; model-free policies get none.
    """
    if policy in MODEL_FREE_POLICIES:
        return {}
    out = {}
    for key, value in options.items():
        owner = next((p for prefix, p in OPTION_OWNERS.items() if key.startswith(prefix)),
                     None)
        if owner in (None, policy):
            out[key] = value
    return out


@dataclass(frozen=True)
class Point:
    """One point of a figure: a series name, its x value and the run that measures it."""

    series: str
    x: float
    cfg: RunConfig


@dataclass
class PointResult:
    """The trial records of one point (seed order), or why it was skipped."""

    point: Point
    records: List[dict] = field(default_factory=list)
    skipped: Optional[str] = None

    def values(self, key: str) -> np.ndarray:
        """(K,) the per-trial values of ``key`` (None as NaN)."""
        return np.array([np.nan if r[key] is None else r[key] for r in self.records], float)

    def mean(self, key: str = 'throughput_mbps') -> Optional[float]:
        """Mean over trials of ``key`` (None if skipped or all missing)."""
        v = self.values(key)
        v = v[np.isfinite(v)]
        return float(v.mean()) if v.size else None

    def ci95(self, key: str = 'throughput_mbps') -> Optional[float]:
        """95 % Student-t half-width over trials of ``key`` (None below two trials)."""
        from hlwnet_ros.engine.trials import ci95_half_width
        v = self.values(key)
        return ci95_half_width(v[np.isfinite(v)])

    def mean_interval_s(self) -> Optional[float]:
        """Mean of every update interval the policy scheduled in the trials (pooled), s."""
        count = sum(r['interval_count'] for r in self.records)
        return sum(r['interval_sum_s'] for r in self.records) / count if count else None


def trial_record(result) -> dict:
    """The JSON-safe scalars of one :class:`~hlwnet_ros.engine.metrics.TrialResult`."""
    runtimes = np.asarray(result.decision_runtimes_s, dtype=float)
    return {
        'seed': int(result.seed),
        'throughput_mbps': float(result.throughput_mbps),
        'satisfaction': float(result.satisfaction),
        'hho': int(result.hho), 'vho': int(result.vho),
        'handovers_per_ue_per_s': float(result.handovers_per_ue_per_s),
        'lb_executions_per_ue': float(result.lb_executions_per_ue),
        'lb_executions_per_ue_per_s': float(result.lb_executions_per_ue_per_s),
        'mean_update_interval_s': (None if result.mean_update_interval_s is None
                                   else float(result.mean_update_interval_s)),
        'interval_sum_s': float(result.interval_sum_s),
        'interval_count': int(result.interval_count),
        'decision_calls': int(runtimes.size),
        'runtime_median_s': float(np.median(runtimes)) if runtimes.size else None,
    }


def limit_threads() -> None:
    """One BLAS/OpenMP thread in this process (workers already fill the cores)."""
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1)


def run_job(job: tuple) -> dict:
    """Run one trial ``(cfg, seed)`` and return its record (local workers and Dask alike)."""
    import time
    from hlwnet_ros.engine.simulation import run_trial
    cfg, seed = job
    ensure_policies()
    limit_threads()
    start = time.process_time()
    record = trial_record(run_trial(cfg, seed))
    record['cpu_s'] = time.process_time() - start  # the budget, whatever the machine's load
    return record


def _warm_up(cfg: RunConfig) -> None:
    """Load the map and models and compile kernels once, before the workers fork."""
    from hlwnet_ros.engine.simulation import run_trial
    run_trial(cfg.replace(duration_s=2 * cfg.scenario.step_s, trials=1), cfg.seed)


class Runner:
    """Runs the trials of many points; see the module docstring.

    Args:
        workers: local processes (default all cores; 1 runs in this process).
        scheduler: Dask scheduler address (``tcp://HOST:PORT``); None = local pool.
        cache: the trial cache, or None for no caching.
        progress: show a progress bar on stderr.
    """

    def __init__(self, workers: Optional[int] = None, scheduler: Optional[str] = None,
                 cache: Optional[TrialCache] = None, progress: bool = False):
        if workers is not None and workers < 1:
            raise ConfigError(f'--workers must be at least 1, got {workers}')
        if scheduler is not None and '://' not in scheduler:
            raise ConfigError(f'--scheduler must be a Dask address like tcp://HOST:PORT, '
                              f'got {scheduler!r}')
        self.workers = workers or os.cpu_count() or 1
        self.scheduler = scheduler
        self.cache = cache
        self.progress = progress
        self.trials_run = 0
        """Trials actually simulated (not answered from the cache)."""
        self.cpu_s = 0.0
        """CPU seconds of the distinct trials returned so far (cached ones included)."""
        self._checked = {}
        self._seen = set()

    def run(self, points: List[Point]) -> List[PointResult]:
        """Every trial of every point; results in the order of ``points``."""
        ensure_policies()
        results = [PointResult(p) for p in points]
        wanted = {}   # cache key -> (cfg, seed)
        slots = []    # per point: list of keys in seed order
        for res in results:
            res.skipped = self._check(res.point.cfg)
            keys = []
            if res.skipped is None:
                for k in range(res.point.cfg.trials):
                    seed = res.point.cfg.seed + k
                    key = trial_key(res.point.cfg, seed)
                    wanted.setdefault(key, (res.point.cfg, seed))
                    keys.append(key)
            slots.append(keys)
        records = self._records(wanted)
        for res, keys in zip(results, slots):
            res.records = [records[k] for k in keys]
        for key in set(wanted) - self._seen:
            self._seen.add(key)
            self.cpu_s += records[key].get('cpu_s') or 0.0
        return results

    def _check(self, cfg: RunConfig) -> Optional[str]:
        """Warm the caches with a two-step run; the reason if the point cannot run."""
        what = (cfg.policy, repr(sorted(cfg.policy_options.items())), cfg.scenario, cfg.ues,
                cfg.mobility)
        if what not in self._checked:
            limit_threads()
            try:
                _warm_up(cfg)
                self._checked[what] = None
            except ModelFileError as exc:
                self._checked[what] = f'model file missing or incompatible: {exc}'
        return self._checked[what]

    def run_jobs(self, fn, jobs: Dict[str, tuple], desc: str = 'trials') -> Dict[str, dict]:
        """``{key: fn(job)}`` for jobs other than engine trials, cached and fanned out alike.

        The same cache, workers and progress bar as :meth:`run`. ``fn`` must be a
        module-level function returning a JSON-safe dict (with ``cpu_s``, counted in
        :attr:`cpu_s`); each key must cover everything its job's result depends on.
        """
        records = self._records(jobs, fn, desc)
        for key in set(jobs) - self._seen:
            self._seen.add(key)
            self.cpu_s += records[key].get('cpu_s') or 0.0
        return records

    def _records(self, wanted: Dict[str, tuple], fn=None, desc: str = 'trials'
                 ) -> Dict[str, dict]:
        out = {}
        todo = {}
        for key, job in wanted.items():
            record = self.cache.get(key) if self.cache is not None else None
            if record is not None:
                out[key] = record
            else:
                todo[key] = job
        for key, record in self._execute(todo, fn or run_job, desc):
            out[key] = record
            self.trials_run += 1
            if self.cache is not None:
                self.cache.put(key, record)
        return out

    def _execute(self, todo: Dict[str, tuple], fn, desc: str):
        if not todo:
            return
        bar = _bar(len(todo), self.progress, desc)
        try:
            if self.scheduler is not None:
                stream = _dask_stream(self.scheduler, todo, fn)
            elif self.workers <= 1 or len(todo) == 1:
                stream = ((key, fn(job)) for key, job in todo.items())
            else:
                stream = _pool_stream(min(self.workers, len(todo)), todo, fn)
            for key, record in stream:
                bar.update(1)
                yield key, record
        finally:
            bar.close()


def _pool_stream(workers: int, todo: Dict[str, tuple], fn=run_job):
    import multiprocessing
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context('fork' if 'fork' in methods else None)
    with ProcessPoolExecutor(max_workers=workers, mp_context=context,
                             initializer=limit_threads) as pool:
        futures = {pool.submit(fn, job): key for key, job in todo.items()}
        for future in as_completed(futures):
            yield futures[future], future.result()


def _dask_stream(address: str, todo: Dict[str, tuple], fn=run_job):
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:
        raise ConfigError('--scheduler needs the distributed package '
                          '(pip install dask distributed)') from None
    try:
        client = Client(address, set_as_default=False, timeout=30)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f'--scheduler {address}: cannot connect ({exc})') from None
    with client:
        futures = {client.submit(fn, job, key=f'hlwnet-trial-{key}', pure=False): key
                   for key, job in todo.items()}
        for future in dask_completed(futures, loop=client.loop):
            yield futures[future], future.result()


def _bar(total: int, enabled: bool, desc: str = 'trials'):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit=desc.rstrip('s'), file=sys.stderr,
                disable=not enabled)


def mean_intervals(results: List[PointResult], series: str, step_s: float) -> dict:
    """``{x: mean update interval (s, on the step grid)}`` of one series' points."""
    out = {}
    for res in results:
        if res.point.series == series and res.skipped is None:
            mean = res.mean_interval_s()
            if mean is not None:
                out[res.point.x] = max(step_s, round(mean / step_s) * step_s)
    return out


def in_series_order(results: List[PointResult], names) -> List[PointResult]:
    """``results`` sorted by the position of their series in ``names``, then by x."""
    rank = {name: i for i, name in enumerate(names)}
    return sorted(results, key=lambda r: (rank.get(r.point.series, len(rank)), r.point.x))
