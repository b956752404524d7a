"""``hlwnet bench engine``: wall time of whole engine runs (target: GT@0.44 s run <= 0.3 s).

Rows:

* ``engine-map-build``: building the ji2024 SINR map with a cold cache (a temporary folder);
* ``engine``: one 10 s, 50-UE, GT@0.44 s trial (RWP, 1 m/s, ideal lag) with the map cached;
* ``engine-sss``: the same trial with SSS@0.44 s (the engine's own per-step cost);
* ``engine-ms-atcnn-extra``: what a 10 s, 50-UE ``ms-atcnn`` run (5 m/s, the most updates)
  costs beyond SSS@0.44 s of the same size (target <= 0.5 s): the wall time of a fresh
  ``hlwnet simulate`` process of each, in interleaved pairs (SSS, then MS-ATCNN), the row's
  median / min / max over the pairs' differences (3 pairs, 2 with ``--quick``). The extras
  give each policy's best process time and ``warm_extra_us``, the best pair's difference of
  the same two trials in this (warm) process.

The authors' code needs 6.8 s for the GT run and 1.9 s with SSS, and 69 s for MS-ATCNN.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hlwnet_ros.bench.timing import measure, row

#: The benchmarked run: N_u = 50, 10 s, update interval 0.44 s (MODEL.md §8.4, 5 m/s Aver).
BENCH_UES = 50
BENCH_DURATION_S = 10.0
BENCH_INTERVAL_S = 0.44
#: Mean speed of the MS-ATCNN extra-cost row, m/s (MODEL.md §5's fastest: shortest intervals).
EXTRA_SPEED_MPS = 5.0
#: Target of the MS-ATCNN extra cost over SSS, microseconds.
EXTRA_TARGET_US = 500000.0


def _map_build_row(sc) -> dict:
    from hlwnet_ros.physics.channel import make_channel
    from hlwnet_ros.physics.sinr_map import clear_memory_cache
    with tempfile.TemporaryDirectory(prefix='hlwnet-bench-map-') as cache_dir:
        def build():
            clear_memory_cache()
            make_channel(sc, cache_dir=cache_dir)
        timing = measure(build, repeats=1, warmup=0)
    clear_memory_cache()
    return row('engine-map-build', 0, timing, cache='cold')


def _trial_row(name: str, policy: str, quick: bool) -> dict:
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.engine.simulation import run_trial
    cfg = RunConfig(policy=policy, interval_s=BENCH_INTERVAL_S, ues=BENCH_UES,
                    duration_s=BENCH_DURATION_S)
    seeds = iter(range(10**6))
    timing = measure(lambda: run_trial(cfg, next(seeds)), repeats=3 if quick else 10,
                     warmup=1)
    return row(name, BENCH_UES, timing, steps=cfg.n_steps, interval_s=BENCH_INTERVAL_S,
               target_us=300000.0 if policy == 'gt' else None)


def _simulate_args(policy: str, ues: int, duration_s: float, speed_mps: float) -> list:
    args = [sys.executable, '-m', 'hlwnet_ros', 'simulate', '--policy', policy,
            '--ues', str(ues), '--duration', str(duration_s), '--speed', str(speed_mps),
            '--workers', '1', '--quiet']
    return args + (['--interval', str(BENCH_INTERVAL_S)] if policy == 'sss' else [])


def _process_seconds(args: list) -> float:
    """Wall time of one fresh process running ``args`` with this process's ``hlwnet_ros``."""
    import hlwnet_ros
    root = str(Path(hlwnet_ros.__file__).resolve().parent.parent)
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([root] + [p for p in [env.get('PYTHONPATH')] if p])
    start = time.perf_counter()
    # cwd = the package's parent: ``-m`` puts the working folder first on sys.path
    subprocess.run(args, cwd=root, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def extra_cost_row(pairs: int = 3, ues: int = BENCH_UES, duration_s: float = BENCH_DURATION_S,
                   speed_mps: float = EXTRA_SPEED_MPS) -> dict:
    """``engine-ms-atcnn-extra``: ms-atcnn minus SSS@0.44 s, fresh processes in pairs."""
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.engine.simulation import run_trial
    sss = _simulate_args('sss', ues, duration_s, speed_mps)
    ms = _simulate_args('ms-atcnn', ues, duration_s, speed_mps)
    _process_seconds(ms)  # warm-up: SINR map, page cache, any compilation cache
    times = [(_process_seconds(sss), _process_seconds(ms)) for _ in range(pairs)]
    extra_us = [(b - a) * 1e6 for a, b in times]
    cfgs = (RunConfig(policy='sss', interval_s=BENCH_INTERVAL_S, ues=ues,
                      duration_s=duration_s, speed_mps=speed_mps),
            RunConfig(policy='ms-atcnn', ues=ues, duration_s=duration_s, speed_mps=speed_mps))
    warm = []
    for k in range(pairs + 1):  # the first pair warms this process up
        seconds = []
        for cfg in cfgs:
            start = time.perf_counter()
            run_trial(cfg, 0)
            seconds.append(time.perf_counter() - start)
        if k:
            warm.append((seconds[1] - seconds[0]) * 1e6)
    timing = {'median_us': statistics.median(extra_us), 'min_us': min(extra_us),
              'max_us': max(extra_us), 'repeats': pairs}
    return row('engine-ms-atcnn-extra', ues, timing, duration_s=duration_s,
               speed_mps=speed_mps, interval_s=BENCH_INTERVAL_S,
               sss_process_us=min(a for a, _ in times) * 1e6,
               ms_atcnn_process_us=min(b for _, b in times) * 1e6,
               warm_extra_us=min(warm), target_us=EXTRA_TARGET_US)


def run(quick: bool = False) -> list:
    """The engine benchmark rows (map build cold, GT and SSS runs warm, MS-ATCNN's extra)."""
    from hlwnet_ros.scenario import PRESETS
    rows = [_map_build_row(PRESETS['ji2024'])]
    rows.append(_trial_row('engine', 'gt', quick))
    rows.append(_trial_row('engine-sss', 'sss', quick))
    rows.append(extra_cost_row(pairs=2 if quick else 3))
    return rows
