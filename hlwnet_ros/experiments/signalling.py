"""``signalling``: throughput and handovers versus the backhaul signalling delay.

A study the paper does not have. Each handover admission waits an emulated backhaul delay
at its target AP (``hlwnet run --signalling-delay``: 0, 10, 50, 100, 200, 500 ms) before
the target commits the UE; meanwhile the UE stays on its old AP (make-before-break). The
runs are lockstep node-graph runs (composed, in this process: :func:`~hlwnet_ros.graph.
inprocess.run_here`), so the delay is sim time, deterministic per seed, and the delay-0
points equal ``hlwnet simulate``. Series, as in the other experiments:

* ``MS-ATCNN``;
* ``ATCNN@Aver``: ATCNN at a fixed interval, MS-ATCNN's measured mean interval at delay 0
  (the same feedback budget);
* ``GT@Aver (Ideal)``: game theory in ``lb_controller`` at that interval, runtime not
  modelled, so only the signalling delays it.

x is the delay in ms; y the network throughput; the handovers per UE per second are the
second panel of the figure and the feedback-cost table. Trial ``k`` of every point has
seed ``seed + k`` (paired traces). Each run is cached (its configuration, delay, the code
of the engine and of the graph), so an interrupted sweep resumes. The runs use DDS domain
``ROS_DOMAIN_ID``; when it is not set, one derived from the process id (1..101), so a
sweep does not meet a graph on the default domain 0 (its topology check would stop it).
"""

import contextlib
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hlwnet_ros.experiments.outputs import PlotSpec, document, series_from_results
from hlwnet_ros.experiments.runner import ExperimentConfig, Point, PointResult

NAME = 'signalling'
TITLE = 'Throughput and handovers versus the backhaul signalling delay (node graph)'
PLOT = PlotSpec(TITLE, 'signalling delay (ms)', 'network throughput (Mbps)')
SERIES = ('MS-ATCNN', 'ATCNN@Aver', 'GT@Aver (Ideal)')
HANDOVERS_LABEL = 'handovers per UE per s'


@dataclass
class Config(ExperimentConfig):
    """The delay sweep."""

    trials: int = 3
    duration_s: float = 5.0
    delays_ms: tuple = (0, 10, 50, 100, 200, 500)
    """Emulated backhaul delays, ms."""
    jitter: float = 0.0
    """Jitter as a fraction of each delay (uniform +/-, seeded per handover)."""
    ues: int = 20
    """Number of UEs."""
    speed_mps: float = 3.0
    """Average speed, m/s."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized sweep (seconds)."""
        return cls(trials=1, delays_ms=(0, 200), ues=3, duration_s=0.5)


def run(cfg: Config, runner) -> dict:
    """Run the sweep (MS-ATCNN first: its mean interval is the others' Aver)."""
    with tempfile.TemporaryDirectory(prefix='hlwnet-signalling-') as tmp, _own_domain():
        sweep = _Sweep(cfg, runner, Path(tmp))
        results = [sweep.point('MS-ATCNN', d, cfg.run_config('ms-atcnn', **sweep.common))
                   for d in cfg.delays_ms]
        aver_s = _aver_interval(results, cfg)
        for series, policy in (('ATCNN@Aver', 'atcnn'), ('GT@Aver (Ideal)', 'gt')):
            results += [sweep.point(series, d, cfg.run_config(policy, interval_s=aver_s,
                                                              **sweep.common))
                        for d in cfg.delays_ms]
    return document(NAME, TITLE, cfg.to_dict(), series_from_results(results),
                    {}, [], aver_interval_s=aver_s,
                    aver_source='measured MS-ATCNN mean interval at delay 0',
                    graph_runs=sweep.runs, cached_runs=sweep.cached,
                    handovers=series_from_results(results, 'handovers_per_ue_per_s'),
                    signalling_sim_p50_ms=series_from_results(results, 'e2e_sim_p50_ms'),
                    paper_note='The paper has no signalling-delay study; the runs are '
                               'lockstep node-graph runs with the delay in sim time.')


@contextlib.contextmanager
def _own_domain():
    """``ROS_DOMAIN_ID`` as set, else one of this process's own (restored afterwards)."""
    if os.environ.get('ROS_DOMAIN_ID'):
        yield
        return
    os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 101)
    try:
        yield
    finally:
        os.environ.pop('ROS_DOMAIN_ID', None)


class _Sweep:
    """Graph runs of the sweep, each looked up in (and written to) the trial cache."""

    def __init__(self, cfg: Config, runner, tmp: Path):
        self.cfg, self.runner, self.tmp = cfg, runner, tmp
        self.common = dict(ues=cfg.ues, speed_mps=float(cfg.speed_mps))
        self.runs = self.cached = 0

    def point(self, series: str, delay_ms, run_cfg) -> PointResult:
        """The trials of one (series, delay) point."""
        records = [self._record(run_cfg, float(delay_ms) / 1e3, run_cfg.seed + k)
                   for k in range(run_cfg.trials)]
        return PointResult(Point(series, delay_ms, run_cfg), records)

    def _record(self, run_cfg, delay_s: float, seed: int) -> dict:
        cache = getattr(self.runner, 'cache', None)
        key = _key(run_cfg, seed, delay_s, self.cfg.jitter)
        record = cache.get(key) if cache is not None else None
        if record is not None:
            self.cached += 1
            return record
        record = graph_record(run_cfg.replace(seed=seed, trials=1), delay_s,
                              delay_s * self.cfg.jitter, self.tmp / f'run{self.runs}')
        self.runs += 1
        self.runner.trials_run = getattr(self.runner, 'trials_run', 0) + 1
        self.runner.cpu_s = getattr(self.runner, 'cpu_s', 0.0) + record['cpu_s']
        if cache is not None:
            cache.put(key, record)
        return record


def graph_record(cfg, delay_s: float, jitter_s: float, out: Path) -> dict:
    """One lockstep graph run with the delay, as a trial record (the runner's keys)."""
    import shutil
    import time
    from hlwnet_ros.graph.inprocess import run_here
    from hlwnet_ros.graph.orchestrator import RunOptions
    start = time.process_time()
    s = run_here(cfg, RunOptions(out_dir=str(out), overwrite=True, compose=True,
                                 signalling_delay_s=delay_s,
                                 signalling_jitter_s=jitter_s))
    shutil.rmtree(out, ignore_errors=True)  # the bag is not kept
    decisions = s['lb_executions_per_ue'] * cfg.ues
    interval = s['mean_update_interval_s']
    return {'seed': cfg.seed, 'throughput_mbps': s['throughput_mbps'],
            'satisfaction': s['satisfaction'], 'hho': s['handovers']['hho'],
            'vho': s['handovers']['vho'],
            'handovers_per_ue_per_s': s['handovers_per_ue_per_s'],
            'lb_executions_per_ue': s['lb_executions_per_ue'],
            'lb_executions_per_ue_per_s': s['lb_executions_per_ue_per_s'],
            'mean_update_interval_s': interval,
            'interval_sum_s': (interval or 0.0) * decisions, 'interval_count': int(decisions),
            'e2e_sim_p50_ms': s['signalling_latency_sim_ms']['end_to_end']['p50'],
            'signalling_attempts': s['signalling_attempts'],
            'cpu_s': time.process_time() - start}


def _aver_interval(results, cfg: Config) -> float:
    """MS-ATCNN's pooled mean interval at the smallest delay, on the step grid."""
    step_s = cfg.load_scenario().step_s
    first = min(results, key=lambda r: r.point.x)
    mean = first.mean_interval_s() or step_s
    return max(step_s, round(mean / step_s) * step_s)


def _key(run_cfg, seed: int, delay_s: float, jitter: float) -> str:
    """Cache key: the engine trial's key plus the delay and the graph's code."""
    from hlwnet_ros.experiments.cache import trial_key
    sha = hashlib.sha256(trial_key(run_cfg, seed).encode())
    sha.update(json.dumps({'graph': 'lockstep-composed', 'delay_s': delay_s,
                           'jitter': jitter}).encode())
    sha.update(_graph_code_digest().encode())
    return sha.hexdigest()


def _graph_code_digest() -> str:
    root = Path(__file__).resolve().parent.parent
    sha = hashlib.sha256()
    for folder in ('nodes', 'graph', 'middleware'):
        for path in sorted((root / folder).rglob('*.py')):
            sha.update(path.read_bytes())
    for path in sorted((root.parent / 'msg_schemas').rglob('*.*')):
        sha.update(path.read_bytes())
    return sha.hexdigest()


def write_extra(out_dir, doc: dict) -> list:
    """Redraw ``NAME.png`` with two panels: throughput and handovers vs the delay."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from hlwnet_ros.experiments.outputs import _draw_series
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.4))
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for ax, key, label in ((axes[0], 'series', PLOT.ylabel),
                           (axes[1], 'handovers', HANDOVERS_LABEL)):
        blocks = doc.get(key) or {}
        for k, name in enumerate(blocks):
            _draw_series(ax, blocks[name], name, colours[k % len(colours)], PLOT, k,
                         len(blocks))
        ax.set_xlabel(PLOT.xlabel)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if blocks:
            ax.legend(fontsize=7, loc='best')
    fig.suptitle(TITLE, fontsize=10)
    fig.tight_layout()
    path = Path(out_dir) / f'{doc["name"]}.png'
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return [path]
