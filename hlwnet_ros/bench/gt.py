"""``hlwnet bench gt``: GT per call, compiled versus the numpy baseline, on static snapshots.

Snapshots follow the ji2024 set-up: UEs uniform in the room, requirements from
:func:`hlwnet_ros.traffic.draw_rates`, SINR from the real channel (map lookup), N_f = 5,
equal shares. Rows, for N_u = 10, 20, 50, 100:

* ``gt``: :func:`~hlwnet_ros.policies.game_theory.solve_gt` per call, with the mean
  satisfaction it reaches, the authors' value (``ji2024_mean_satisfaction``), SSS's, the
  speed-up over the baseline and whether both made identical decisions on every snapshot;
* ``gt-reference``: :func:`~hlwnet_ros.policies.game_theory_reference.solve_gt_reference`;
* ``gt-first-call`` (``ues`` = 10): the first call in a fresh process with an empty numba
  cache (compilation included); ``cached_first_call_us`` is the same with the cache filled.

Targets: ``gt`` <= 1 ms at N_u = 100 and >= 20x ``gt-reference``. The authors' Python GT
took 7.8 / 28.5 / 197 / 1,075 ms per call at N_u = 10 / 20 / 50 / 100 on this machine.
"""

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from hlwnet_ros.bench.timing import measure, row

#: UE counts benchmarked.
SIZES = (10, 20, 50, 100)
#: The authors' GT mean satisfaction on static snapshots (N_f = 5, equal share).
JI2024_MEAN_SATISFACTION = {10: 0.889, 20: 0.820, 50: 0.656, 100: 0.457}
#: The authors' GT per call measured on this machine, microseconds.
JI2024_PER_CALL_US = {10: 7.8e3, 20: 28.5e3, 50: 197e3, 100: 1075e3}
#: Seed of the snapshot streams (each N_u has its own child stream).
BENCH_SEED = 2024

_FIRST_CALL_SCRIPT = """
import json, time
t0 = time.perf_counter()
import numpy as np
from hlwnet_ros.policies.game_theory import solve_gt
t1 = time.perf_counter()
rng = np.random.default_rng(0)
sinr = rng.uniform(-20.0, 40.0, (10, 17))
solve_gt(20.0 * np.log2(1.0 + 10.0 ** (sinr / 10.0)), sinr, rng.uniform(10, 500, 10), rng)
t2 = time.perf_counter()
print(json.dumps({'import_us': (t1 - t0) * 1e6, 'first_call_us': (t2 - t1) * 1e6}))
"""


def make_snapshots(sc, channel, n_ues: int, count: int, seed: int) -> list:
    """``count`` static snapshots ``(capacity, sinr, rates, gt_seed)`` of ``n_ues`` UEs."""
    from hlwnet_ros.physics.capacity import capacity_mbps
    from hlwnet_ros.traffic import draw_rates
    snaps = []
    for child in np.random.SeedSequence([seed, n_ues]).spawn(count):
        rng = np.random.default_rng(child)
        xy = rng.uniform((0.0, 0.0), (sc.room_length_m, sc.room_width_m), (n_ues, 2))
        sinr = channel.sinr_db(xy)
        rates = draw_rates(sc, n_ues, rng)
        snaps.append((capacity_mbps(sinr, sc), sinr, rates, int(rng.integers(2**31))))
    return snaps


def _solve_all(solver, snaps, sc) -> list:
    return [solver(cap, sinr, rates, np.random.default_rng(gt_seed), sc.gt_candidates,
                   sc.gt_target_satisfaction, sc.gt_max_rounds)
            for cap, sinr, rates, gt_seed in snaps]


def _mean_satisfaction(assocs, snaps, sc) -> float:
    from hlwnet_ros.network.allocation import mean_satisfaction
    return float(np.mean([mean_satisfaction(a, cap, rates, sc)
                          for a, (cap, _, rates, _) in zip(assocs, snaps)]))


def _timing(solver, snaps, sc, repeats: int) -> dict:
    """Per-call timing cycling through the snapshots, each call on its own seeded stream.

    The streams are built before timing so that the calls time the solver only.
    """
    warmup = 1
    calls = iter([(snaps[k % len(snaps)], np.random.default_rng(snaps[k % len(snaps)][3]))
                  for k in range(warmup + repeats)])

    def call():
        (cap, sinr, rates, _), rng = next(calls)
        solver(cap, sinr, rates, rng, sc.gt_candidates, sc.gt_target_satisfaction,
               sc.gt_max_rounds)
    return measure(call, repeats=repeats, warmup=warmup)


def _size_rows(sc, channel, n_ues: int, quick: bool) -> list:
    from hlwnet_ros.policies.game_theory import solve_gt
    from hlwnet_ros.policies.game_theory_reference import solve_gt_reference
    from hlwnet_ros.policies.sss import sss_hosts
    snaps = make_snapshots(sc, channel, n_ues, 20 if quick else 100, BENCH_SEED)
    fast = _solve_all(solve_gt, snaps, sc)
    ref = _solve_all(solve_gt_reference, snaps, sc)
    identical = all(np.array_equal(a, b) for a, b in zip(fast, ref))
    sat = _mean_satisfaction(fast, snaps, sc)
    sss_sat = _mean_satisfaction([sss_hosts(s[1]) for s in snaps], snaps, sc)
    fast_t = _timing(solve_gt, snaps, sc, 50 if quick else 300)
    ref_t = _timing(solve_gt_reference, snaps, sc, 5 if quick else 20)
    common = {'snapshots': len(snaps), 'n_candidates': sc.gt_candidates,
              'ji2024_mean_satisfaction': JI2024_MEAN_SATISFACTION[n_ues]}
    return [
        row('gt', n_ues, fast_t, mean_satisfaction=sat, sss_mean_satisfaction=sss_sat,
            speedup_vs_reference=ref_t['median_us'] / fast_t['median_us'],
            identical_decisions=identical, target_us=1000.0 if n_ues == 100 else None,
            ji2024_per_call_us=JI2024_PER_CALL_US[n_ues], **common),
        row('gt-reference', n_ues, ref_t, mean_satisfaction=_mean_satisfaction(ref, snaps, sc),
            **common),
    ]


def _first_call(cache_dir: str) -> dict:
    """Import and first-call time of ``solve_gt`` in a fresh process using ``cache_dir``."""
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir,
               PYTHONPATH=os.pathsep.join([root, os.environ.get('PYTHONPATH', '')]))
    out = subprocess.run([sys.executable, '-c', _FIRST_CALL_SCRIPT], env=env, check=True,
                         capture_output=True, text=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def first_call_row() -> dict:
    """``gt-first-call``: compile-from-scratch first call, plus the cached first call."""
    with tempfile.TemporaryDirectory(prefix='hlwnet-bench-numba-') as cache_dir:
        cold = _first_call(cache_dir)
        warm = _first_call(cache_dir)
    us = cold['first_call_us']
    return row('gt-first-call', 10, {'median_us': us, 'min_us': us, 'max_us': us, 'repeats': 1},
               import_us=cold['import_us'], cached_first_call_us=warm['first_call_us'])


def run(quick: bool = False) -> list:
    """The GT benchmark rows (see the module docstring)."""
    from hlwnet_ros.physics.channel import make_channel
    from hlwnet_ros.scenario import PRESETS
    sc = PRESETS['ji2024']
    channel = make_channel(sc)
    rows = [first_call_row()]
    for n_ues in SIZES:
        rows.extend(_size_rows(sc, channel, n_ues, quick))
    return rows
