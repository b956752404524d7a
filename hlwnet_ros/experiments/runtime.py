"""``runtime``: measured runtime per decision vs the number of UEs (paper Fig. 13).

For N_u = 10, 20, ..., 100 and ``trials`` random snapshots each (the world of trial seed
+ k at step 0, every UE on its SSS host), this machine times

* ``SSS`` and ``GT``: one decision round for all N_u UEs (``Policy.decide``), the way the
  network-centric methods run;
* ``ATCNN``: one target UE's decision (``decide_one``, the mirror input of 100 slots);
* ``MSNN``: one UE's update interval (``MsnnSet.predict_one``).

The fast calls are repeated ``inner`` times per snapshot and the median kept; ``y`` is the
median over snapshots in microseconds, ``ci95`` the half-width of the order-statistic 95 %
interval of that median. Runs in this process, one BLAS thread (the runner's workers are
not used: parallel timing would measure contention). The paper's numbers were measured in
MATLAB on an i5-10500.
"""

import time
from dataclasses import dataclass

import numpy as np

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments.outputs import (PlotSpec, claim_row, document, evaluate_claim,
                                            value_at)
from hlwnet_ros.experiments.runner import ExperimentConfig, ensure_policies, limit_threads

NAME = 'runtime'
TITLE = 'Algorithm runtime versus the number of UEs'
PLOT = PlotSpec(TITLE, 'number of UEs', 'runtime per decision (us)', logy=True)
SERIES = ('SSS', 'GT', 'ATCNN', 'MSNN')


@dataclass
class Config(ExperimentConfig):
    """The sweep of Fig. 13 (``trials`` = snapshots per UE count)."""

    trials: int = 20
    ue_counts: tuple = (10, 20, 30, 40, 50, 60, 70, 80, 90, 100)
    """Numbers of UEs N_u."""
    inner: int = 20
    """Repeats of the fast calls (SSS, ATCNN, MSNN) per snapshot."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized sweep (seconds)."""
        return cls(trials=3, ue_counts=(10, 100), inner=5)


def snapshot(cfg: Config, n_ues: int, seed: int):
    """``(observation, policy generator)`` of trial ``seed`` at step 0 with SSS hosts."""
    from hlwnet_ros.engine.observation import ObservationBuilder
    from hlwnet_ros.engine.world import World
    from hlwnet_ros.policies.sss import sss_hosts
    world, rng = World.for_trial(cfg.run_config('sss', interval_s=0.01, ues=n_ues), seed)
    state = world.state()
    obs = ObservationBuilder('oracle').build(state, sss_hosts(state.sinr_db), np.arange(n_ues))
    return obs, rng


def load_models(cfg: Config) -> dict:
    """The shipped ATCNN and ``paper`` MSNNs (a missing one is left out: its series skips)."""
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    from hlwnet_ros.learning.msnn_inference import MsnnSet
    sc = cfg.load_scenario()
    out = {}
    for name, load in (('ATCNN', lambda: AtcnnModel.load(None, sc)),
                       ('MSNN', lambda: MsnnSet.load(scenario=sc))):
        try:
            out[name] = load()
        except ModelFileError:
            pass
    return out


def timers(cfg: Config, n_ues: int, rng, models: dict) -> dict:
    """Series name -> ``f(obs) -> seconds`` of one call, for the methods that can run."""
    from hlwnet_ros.policies.base import PolicyContext
    from hlwnet_ros.policies.registry import make_policy
    ctx = PolicyContext(scenario=cfg.load_scenario(), n_ues=n_ues, rng=rng, interval_s=0.01)
    everyone = np.arange(n_ues)
    sss, gt = make_policy('sss', ctx), make_policy('gt', ctx)
    out = {'SSS': lambda obs: _repeat(cfg.inner, sss.decide, obs, everyone),
           'GT': lambda obs: _repeat(1, gt.decide, obs, everyone)}
    if 'ATCNN' in models:
        out['ATCNN'] = lambda obs: _repeat(cfg.inner, models['ATCNN'].decide_one, obs.sinr_db,
                                           obs.rates_mbps, 0)
    if 'MSNN' in models:
        out['MSNN'] = lambda obs: _msnn_time(cfg, models['MSNN'], obs)
    return out


def _msnn_time(cfg: Config, msnn, obs) -> float:
    """One UE's MSNN call on its features against its host (UE 0)."""
    from hlwnet_ros.learning.msnn_features import msnn_features
    from hlwnet_ros.physics.geometry import ap_positions, ap_types
    sc = cfg.load_scenario()
    host = obs.association[:1]
    z = msnn_features(obs.sinr_db[:1], obs.positions[:1], obs.velocities[:1], host,
                      ap_positions(sc)[:, :2])[0]
    return _repeat(cfg.inner, msnn.predict_one, int(ap_types(sc)[host[0]]), *z)


def _repeat(times: int, fn, *args) -> float:
    """Median wall time of ``times`` calls of ``fn(*args)`` after one warm-up, seconds."""
    fn(*args)
    samples = []
    for _ in range(times):
        start = time.perf_counter()
        fn(*args)
        samples.append(time.perf_counter() - start)
    return float(np.median(samples))


def median_ci(samples_us) -> tuple:
    """``(median, half-width of the order-statistic 95 % interval)`` of the samples."""
    x = np.sort(np.asarray(samples_us, dtype=float))
    n = len(x)
    k = 1.96 * np.sqrt(n) / 2.0
    lo, hi = int(max(0, np.floor(n / 2 - k))), int(min(n - 1, np.ceil(n / 2 + k)))
    return float(np.median(x)), (float(x[hi] - x[lo]) / 2.0 if n > 1 else None)


def run(cfg: Config, runner=None) -> dict:
    """Time every method at every UE count and return the experiment document."""
    ensure_policies()
    limit_threads()
    series = {name: {'x': [], 'y': [], 'ci95': [], 'n': []} for name in SERIES}
    models = load_models(cfg)
    for n_ues in cfg.ue_counts:
        samples = {}
        for k in range(cfg.trials):
            obs, rng = snapshot(cfg, n_ues, cfg.seed + k)
            for name, timer in timers(cfg, n_ues, rng, models).items():
                samples.setdefault(name, []).append(1e6 * timer(obs))
        for name, values in samples.items():
            median, ci = median_ci(values)
            block = series[name]
            block['x'].append(n_ues)
            block['y'].append(median)
            block['ci95'].append(ci)
            block['n'].append(len(values))
    skipped = {name: 'model file missing' for name in SERIES if not series[name]['x']}
    series = {name: block for name, block in series.items() if block['x']}
    claims = [evaluate_claim(c, series) for c in paper.CLAIMS[NAME]]
    for n_ues, ratio in paper.GT_OVER_MS_ATCNN.items():
        gt, atcnn, msnn = (value_at(series, s, n_ues) for s in ('GT', 'ATCNN', 'MSNN'))
        ours = gt / (atcnn + msnn) if None not in (gt, atcnn, msnn) else None
        claims.append(claim_row(f'GT / (ATCNN + MSNN) at {n_ues} UEs', ratio, ours))
    from hlwnet_ros.policies.game_theory import JI2024_GT_RUNTIME_S
    return document(NAME, TITLE, cfg.to_dict(), series, paper.PAPER[NAME], claims,
                    skipped=skipped, paper_note=paper.NOTES[NAME],
                    authors_python_gt_runtime_us={n: 1e6 * s
                                                  for n, s in JI2024_GT_RUNTIME_S.items()})
