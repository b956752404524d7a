"""``hlwnet bench bag``: the recorder's cost per message (``run(quick) -> rows``).

One step of a 20-UE run as the recorder sees it: ``/clock``, 20 channel states, the network
snapshot, the throughput, 17 AP states and 40 step completions (80 messages, serialized
once up front). Rows, in microseconds per *message*:

* ``bag-write``: :meth:`~hlwnet_ros.bags.writer.BagRecorder.write` including its share of
  moving batches into zstd chunks and writing them (everything on the callback thread);
* ``bag-close``: finalising the bag, per message written.

``median_us`` is wall time, ``cpu_us`` the process CPU time (what the recorder's core
spends, whatever else the machine runs).
"""

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

N_UES, N_APS = 20, 17


def step_messages(reg, step):
    """``[(topic, type, cdr bytes)]`` of one step of a 20-UE run."""
    t = reg.message_class('builtin_interfaces/msg/Time')(sec=step // 100,
                                                         nanosec=(step % 100) * 10_000_000)
    m = reg.message_class
    p = 'hlwnet_msgs/msg/'
    rng = np.random.default_rng(step)
    out = [('/clock', 'rosgraph_msgs/msg/Clock', m('rosgraph_msgs/msg/Clock')(clock=t))]
    for ue in range(N_UES):
        out.append((f'/ue_{ue}/channel_state', p + 'ChannelState', m(p + 'ChannelState')(
            seq=step + 1, stamp=t, step=step, ue_id=ue, n_aps=N_APS,
            sinr_db=rng.normal(size=N_APS), capacity_mbps=rng.random(N_APS))))
    out.append(('/hlwnet/network_snapshot', p + 'NetworkSnapshot', m(p + 'NetworkSnapshot')(
        seq=step + 1, stamp=t, step=step, n_ues=N_UES, n_aps=N_APS,
        sinr_db=rng.normal(size=N_UES * N_APS), capacity_mbps=rng.random(N_UES * N_APS),
        rates_mbps=rng.random(N_UES), association=np.zeros(N_UES, np.int32),
        positions_m=rng.random(2 * N_UES), velocities_mps=rng.random(2 * N_UES))))
    out.append(('/hlwnet/throughput', p + 'StepThroughput', m(p + 'StepThroughput')(
        seq=step + 1, stamp=t, step=step, n_ues=N_UES, throughput_mbps=rng.random(N_UES),
        association=np.zeros(N_UES, np.int32))))
    for ap in range(N_APS):
        out.append((f'/ap_{ap}/state', p + 'ApState', m(p + 'ApState')(
            seq=step + 1, stamp=t, step=step, ap_id=ap, ap_type=1)))
    for k in range(2 * N_UES):
        out.append(('/hlwnet/step_done', p + 'StepDone', m(p + 'StepDone')(
            seq=step + 1, stamp=t, step=step, role=1 + k // N_UES, entity_id=k % N_UES)))
    return [(topic, typ, msg.serialize()) for topic, typ, msg in out]


def measure_write(n_steps=200, compression='zstd'):
    """``(write, close, write CPU, close CPU)`` in us/msg and the message count."""
    from hlwnet_ros.bags.writer import BagRecorder
    from hlwnet_ros.middleware.msg_types import registry
    reg = registry()
    steps = [step_messages(reg, s) for s in range(n_steps)]
    folder = Path(tempfile.mkdtemp(prefix='hlwnet_bench_bag_'))
    try:
        rec = BagRecorder(folder / 'bag', reg, compression=compression)
        for topic, typ, _ in steps[0]:
            rec.add_topic(topic, typ)
        n = sum(len(s) for s in steps)
        t0, c0 = time.perf_counter(), time.process_time()
        for batch in steps:
            for topic, _, data in batch:
                rec.write(topic, data)
        t1, c1 = time.perf_counter(), time.process_time()
        rec.close()
        t2, c2 = time.perf_counter(), time.process_time()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    per = 1e6 / n
    return (t1 - t0) * per, (t2 - t1) * per, (c1 - c0) * per, (c2 - c1) * per, n


def run(quick: bool) -> list:
    """Benchmark rows (median of 3 runs; ``quick``: 1 run of 50 steps)."""
    repeats, n_steps = (1, 50) if quick else (3, 500)
    results = [measure_write(n_steps) for _ in range(repeats)]
    rows = []
    for name, index in (('bag-write', 0), ('bag-close', 1)):
        values = sorted(r[index] for r in results)
        cpu = sorted(r[index + 2] for r in results)
        rows.append({'name': name, 'ues': N_UES, 'median_us': values[len(values) // 2],
                     'min_us': values[0], 'max_us': values[-1], 'repeats': repeats,
                     'cpu_us': cpu[len(cpu) // 2], 'messages': results[0][4],
                     'per': 'message'})
    return rows
