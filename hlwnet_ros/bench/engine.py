"""``hlwnet bench engine``: wall time of whole engine runs (target: GT@0.44 s run <= 0.3 s).

Rows:

* ``engine-map-build``: building the ji2024 SINR map with a cold cache (a temporary folder);
* ``engine``: one 10 s, 50-UE, GT@0.44 s trial (RWP, 1 m/s, ideal lag) with the map cached;
* ``engine-sss``: the same trial with SSS@0.44 s (the engine's own per-step cost).

The authors' code needs 6.8 s for the GT run and 1.9 s with SSS.
"""

import tempfile

from hlwnet_ros.bench.timing import measure, row

#: The benchmarked run: N_u = 50, 10 s, update interval 0.44 s (MODEL.md §8.4, 5 m/s Aver).
BENCH_UES = 50
BENCH_DURATION_S = 10.0
BENCH_INTERVAL_S = 0.44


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


def run(quick: bool = False) -> list:
    """The engine benchmark rows (map build cold, GT and SSS runs warm)."""
    from hlwnet_ros.scenario import PRESETS
    rows = [_map_build_row(PRESETS['ji2024'])]
    rows.append(_trial_row('engine', 'gt', quick))
    rows.append(_trial_row('engine-sss', 'sss', quick))
    return rows
