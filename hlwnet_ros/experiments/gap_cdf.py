"""``gap-cdf``: CDF of MS-ATCNN's throughput gap to the ideal ATCNN@10ms (paper Fig. 5).

Run k (of 200 runs of 10 s) draws its N_u uniformly from {10, ..., 100} and its average
speed from {1, ..., 5} m/s (MODEL.md §9.11) and simulates the same traces (seed + k) twice:
MS-ATCNN and ATCNN re-run every 10 ms, both without runtime. The gap is
(thr(ATCNN@10ms) - thr(MS-ATCNN)) / thr(ATCNN@10ms) in %, on the run's average network
throughput. The series ``gap`` is its empirical CDF (x = gap %, y = probability), with the
Dvoretzky-Kiefer-Wolfowitz 95 % band as ``ci95``.
"""

import math
from dataclasses import dataclass

import numpy as np

from hlwnet_ros.engine.trials import ci95_half_width
from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments.outputs import PlotSpec, claim_row, document, skipped_from_results
from hlwnet_ros.experiments.runner import ExperimentConfig, Point

NAME = 'gap-cdf'
TITLE = 'CDF of the throughput gap of MS-ATCNN to the ideal ATCNN@10ms'
PLOT = PlotSpec(TITLE, 'throughput gap (%)', 'CDF', kind='cdf')
UE_RANGE = (10, 100)
SPEEDS = (1, 2, 3, 4, 5)


@dataclass
class Config(ExperimentConfig):
    """The runs of Fig. 5 (``trials`` = number of runs)."""

    trials: int = 200

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized set of runs (seconds)."""
        return cls(trials=3, duration_s=1.0)


def draws(cfg: Config) -> list:
    """``[(N_u, v), ...]`` of every run, from the seed alone."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 0x6A9]))
    return [(int(rng.integers(UE_RANGE[0], UE_RANGE[1] + 1)), float(rng.choice(SPEEDS)))
            for _ in range(cfg.trials)]


def points(cfg: Config) -> list:
    """Two points per run (MS-ATCNN and ATCNN@10ms), each one trial of seed + k."""
    out = []
    for k, (ues, speed) in enumerate(draws(cfg)):
        common = dict(ues=ues, speed_mps=speed, trials=1, seed=cfg.seed + k)
        out.append(Point('MS-ATCNN', k, cfg.run_config('ms-atcnn', **common)))
        out.append(Point('ATCNN@10ms', k, cfg.run_config('atcnn', interval_s=0.01, **common)))
    return out


def run(cfg: Config, runner) -> dict:
    """Run every pair and return the experiment document."""
    results = runner.run(points(cfg))
    skipped = skipped_from_results(results)
    runs = []
    for (ues, speed), ms, ideal in zip(draws(cfg), results[0::2], results[1::2]):
        if ms.skipped or ideal.skipped:
            continue
        thr_ms, thr_ideal = ms.mean(), ideal.mean()
        runs.append({'run': ms.point.x, 'ues': ues, 'speed_mps': speed,
                     'ms_atcnn_mbps': thr_ms, 'atcnn_10ms_mbps': thr_ideal,
                     'gap_pct': 100.0 * (thr_ideal - thr_ms) / thr_ideal,
                     'ms_atcnn_interval_ms': 1000.0 * (ms.mean_interval_s() or 0.0)})
    gaps = np.array([r['gap_pct'] for r in runs])
    series, claims, stats = {}, [], {}
    if gaps.size:
        series['gap'] = _cdf_block(gaps)
        stats = {'mean_pct': float(gaps.mean()), 'mean_ci95_pct': ci95_half_width(gaps),
                 'median_pct': float(np.median(gaps)),
                 'p95_pct': float(np.percentile(gaps, 95)),
                 'negative_fraction': float(np.mean(gaps < 0)), 'runs': int(gaps.size)}
        claims = [claim_row('mean gap (%)', paper.GAP_MEAN_PCT, stats['mean_pct'],
                            paper.GAP_MEAN_GATE),
                  claim_row('probability of a negative gap', paper.GAP_NEGATIVE_FRACTION,
                            stats['negative_fraction']),
                  claim_row('95th percentile of the gap (%) ("well below 5 %")', 5.0,
                            stats['p95_pct'])]
    return document(NAME, TITLE, cfg.to_dict(), series, {}, claims, skipped=skipped,
                    gap_stats=stats, runs=runs)


def _cdf_block(gaps: np.ndarray) -> dict:
    x = np.sort(gaps)
    n = len(x)
    band = math.sqrt(math.log(2 / 0.05) / (2 * n))  # DKW 95 % half-width
    return {'x': x.tolist(), 'y': (np.arange(1, n + 1) / n).tolist(), 'ci95': [band] * n,
            'n': [n] * n}
