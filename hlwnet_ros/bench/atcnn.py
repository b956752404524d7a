"""``hlwnet bench atcnn``: ATCNN inference time, numpy and torch side by side.

Rows (``ues`` = 100 UEs, the shipped model, one BLAS/torch thread as in a node process):

* ``atcnn-single`` / ``atcnn-single-torch``: one decision (one target UE), microseconds;
* ``atcnn-batched`` / ``atcnn-batched-torch``: every UE of the snapshot decided in one
  call, microseconds per UE (``total_us`` gives the whole call).

Targets: <= 60 us single, <= 5 us per UE batched (paper, MATLAB: 120-184 us per decision).

One more ``atcnn-single`` row at ``ues`` = 50: a single decision reads one (18, 512) float32
block of first-layer weights per UE, 37 kB each, so at 100 UEs the 3.7 MB of weights no
longer fit a 2 MB L2 cache and the call becomes memory-bound; at 50 UEs they do.
"""

import numpy as np

from hlwnet_ros.bench.timing import have_torch, measure, row

N_UES = 100
HALF_UES = 50
THREADS = 1


def snapshot(sc, n_ues: int = N_UES, seed: int = 0) -> tuple:
    """A random static snapshot ``(sinr_db, rates_mbps)`` (positions uniform, traffic model)."""
    from hlwnet_ros.physics.channel import make_channel
    from hlwnet_ros.traffic import draw_rates

    rng = np.random.default_rng(seed)
    xy = rng.uniform((0, 0), (sc.room_length_m, sc.room_width_m), size=(n_ues, 2))
    return make_channel(sc).sinr_db(xy), draw_rates(sc, n_ues, rng)


def run(quick: bool = False) -> list:
    """Time numpy and torch ATCNN inference; returns the benchmark rows."""
    from threadpoolctl import threadpool_limits

    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    from hlwnet_ros.learning.model_files import load_model
    from hlwnet_ros.scenario import load_scenario

    sc = load_scenario('ji2024')
    model = AtcnnModel.load(None, sc)
    arrays, _ = load_model(model.path, 'atcnn', sc)
    sinr, rates = snapshot(sc)
    target = N_UES // 2
    repeats = 20 if quick else 300
    with threadpool_limits(THREADS):
        single = measure(lambda: model.decide_one(sinr, rates, target), repeats=repeats)
        batched = measure(lambda: model.decide_all(sinr, rates), repeats=repeats // 3)
        sinr50, rates50 = snapshot(sc, HALF_UES)
        single50 = measure(lambda: model.decide_one(sinr50, rates50, HALF_UES // 2),
                           repeats=repeats)
    rows = [row('atcnn-single', N_UES, single, threads=THREADS, unit='us per decision'),
            row('atcnn-single', HALF_UES, single50, threads=THREADS, unit='us per decision'),
            row('atcnn-batched', N_UES, per_ue(batched), threads=THREADS,
                unit='us per UE', total_us=batched['median_us'])]
    if have_torch('atcnn'):
        single_t, batched_t = _torch_rows(arrays, sinr, rates, target, repeats)
        rows = rows[:2] + [single_t, rows[2], batched_t]  # each torch row after its numpy one
    return rows


def _torch_rows(arrays, sinr, rates, target, repeats) -> list:
    """``atcnn-single-torch`` and ``atcnn-batched-torch`` (the reference implementation)."""
    from threadpoolctl import threadpool_limits
    from hlwnet_ros.learning import atcnn_torch
    torch_fns = atcnn_torch.torch_decision_fns(arrays, sinr, rates, target)
    old = atcnn_torch.set_threads(THREADS)
    try:
        with threadpool_limits(THREADS):
            single_t = measure(torch_fns['single'], repeats=repeats)
            batched_t = measure(torch_fns['batched'], repeats=repeats // 3)
    finally:
        atcnn_torch.set_threads(old)
    return [row('atcnn-single-torch', N_UES, single_t, threads=THREADS,
                unit='us per decision'),
            row('atcnn-batched-torch', N_UES, per_ue(batched_t), threads=THREADS,
                unit='us per UE', total_us=batched_t['median_us'])]


def per_ue(timing: dict) -> dict:
    """A timing of a whole-snapshot call scaled to microseconds per UE."""
    out = dict(timing)
    for key in ('median_us', 'min_us', 'max_us'):
        out[key] = timing[key] / N_UES
    return out
