"""``hlwnet bench sss``: SSS and SSS with the standard handover, per decision call.

Rows, for N_u = 10, 20, 50, 100 on ji2024 static snapshots (real channel, map lookup):

* ``sss``: :class:`~hlwnet_ros.policies.sss.SssPolicy` deciding for all UEs;
* ``sss-ttt``: :class:`~hlwnet_ros.policies.sss_ttt.SssTttPolicy` deciding for all UEs at
  one step (timers advanced; it is called every step).

The authors' SSS took 42 us per call (mytopo ``runtime_SSS``).
"""

import numpy as np

from hlwnet_ros.bench.gt import BENCH_SEED, SIZES, make_snapshots
from hlwnet_ros.bench.timing import measure, row

#: The authors' SSS runtime per call, microseconds.
JI2024_SSS_US = 42.0


def _observation(snap, step: int, sc):
    from hlwnet_ros.policies.base import Observation
    cap, sinr, rates, _ = snap
    n_ues = rates.shape[0]
    return Observation(step=step, time_s=step * sc.step_s, sinr_db=sinr, capacity_mbps=cap,
                       rates_mbps=rates, association=np.argmax(sinr, axis=1),
                       positions=np.zeros((n_ues, 2)), velocities=np.zeros((n_ues, 2)))


def _policy_row(name: str, sc, snaps, quick: bool) -> dict:
    from hlwnet_ros.policies.base import PolicyContext
    from hlwnet_ros.policies.registry import make_policy
    n_ues = snaps[0][2].shape[0]
    policy = make_policy(name, PolicyContext(scenario=sc, n_ues=n_ues,
                                             rng=np.random.default_rng(BENCH_SEED)))
    ues = np.arange(n_ues)
    state = {'step': 0}

    def call():
        snap = snaps[state['step'] % len(snaps)]
        policy.decide(_observation(snap, state['step'], sc), ues)
        state['step'] += 1
    timing = measure(call, repeats=200 if quick else 2000, warmup=3)
    return row(name, n_ues, timing, ji2024_per_call_us=JI2024_SSS_US)


def run(quick: bool = False) -> list:
    """The SSS benchmark rows (see the module docstring)."""
    from hlwnet_ros.physics.channel import make_channel
    from hlwnet_ros.scenario import PRESETS
    sc = PRESETS['ji2024']
    channel = make_channel(sc)
    rows = []
    for n_ues in SIZES:
        snaps = make_snapshots(sc, channel, n_ues, 20, BENCH_SEED)
        rows.append(_policy_row('sss', sc, snaps, quick))
        rows.append(_policy_row('sss-ttt', sc, snaps, quick))
    return rows
