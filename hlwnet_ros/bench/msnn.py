"""``hlwnet bench msnn``: MSNN inference speed and a whole MS-ATCNN run in the engine.

Rows (median/min/max in microseconds):

* ``msnn-single``: one UE through the numba path (one BLAS thread);
* ``msnn-batched``: 100 UEs at once, **per UE** (``total_us`` holds the whole batch);
* ``msnn-single-torch`` / ``msnn-batched-torch``: the same network in torch (one thread for
  the single row), for comparison with the authors' torch MSNN (68 us per call here);
* ``ms-atcnn-run``: one 10 s, 50-UE ``ms-atcnn`` trial at 5 m/s in the engine (``seconds``
  the whole run, ``policy_seconds`` the time inside the policy's ``decide`` calls).

Targets: 10 us single, 0.2 us per UE batched, 0.5 s for the run.
"""

import sys

import numpy as np

from hlwnet_ros.bench.timing import have_torch, measure, row

BATCH_UES = 100
RUN_UES = 50
RUN_DURATION_S = 10.0
RUN_SPEED_MPS = 5.0  # the fastest evaluation speed: the shortest intervals, most updates


def _features(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.0, 40.0, n), rng.uniform(0.0, np.pi, n),
                            rng.uniform(0.0, 10.0, n)])


def _numpy_rows(model, quick: bool) -> list:
    from threadpoolctl import threadpool_limits
    x1 = _features(1)[0]
    xb = _features(BATCH_UES)
    repeats = 200 if quick else 5000
    with threadpool_limits(limits=1):
        single = measure(lambda: model.predict_one(*x1), repeats=repeats, warmup=20)
    batched = measure(lambda: model.predict(xb), repeats=repeats, warmup=20)
    per_ue = {k: v / BATCH_UES for k, v in batched.items() if k.endswith('_us')}
    per_ue['repeats'] = batched['repeats']
    return [row('msnn-single', 1, single),
            row('msnn-batched', BATCH_UES, per_ue, total_us=batched['median_us'])]


def _torch_rows(model, quick: bool) -> list:
    import torch
    from hlwnet_ros.learning.msnn_torch import FoldedMsnnTorch
    arrays = {'w1': model.w1, 'b1': model.b1, 'w2': model.w2t.T, 'b2': model.b2,
              'w3': model.w3[None, :], 'b3': np.array([model.b3])}
    net = FoldedMsnnTorch(arrays, model.scale_s, model.min_s, model.max_s).eval()
    x1 = torch.as_tensor(_features(1), dtype=torch.float32)
    xb = torch.as_tensor(_features(BATCH_UES), dtype=torch.float32)
    repeats = 100 if quick else 2000
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        with torch.inference_mode():
            single = measure(lambda: net(x1), repeats=repeats, warmup=20)
        torch.set_num_threads(threads)
        with torch.inference_mode():
            batched = measure(lambda: net(xb), repeats=repeats, warmup=20)
    finally:
        torch.set_num_threads(threads)
    per_ue = {k: v / BATCH_UES for k, v in batched.items() if k.endswith('_us')}
    per_ue['repeats'] = batched['repeats']
    return [row('msnn-single-torch', 1, single),
            row('msnn-batched-torch', BATCH_UES, per_ue, total_us=batched['median_us'])]


def _engine_row(quick: bool) -> list:
    from threadpoolctl import threadpool_limits
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.engine.simulation import TrialRunner
    from hlwnet_ros.policies.registry import POLICIES
    if 'ms-atcnn' in POLICIES:
        cfg = RunConfig(policy='ms-atcnn', ues=RUN_UES, duration_s=RUN_DURATION_S,
                        speed_mps=RUN_SPEED_MPS, seed=0)

        def trial():
            return TrialRunner(cfg, 0).run()
    else:  # not registered yet: the same run with the policy handed to the engine
        from hlwnet_ros.policies.base import PolicyContext
        from hlwnet_ros.policies.ms_atcnn import MsAtcnnPolicy
        cfg = RunConfig(policy='sss-ttt', ues=RUN_UES, duration_s=RUN_DURATION_S,
                        speed_mps=RUN_SPEED_MPS, seed=0)
        ctx = PolicyContext(scenario=cfg.scenario, n_ues=RUN_UES, rng=np.random.default_rng(0))

        def trial():
            return TrialRunner(cfg, 0, policy=MsAtcnnPolicy(ctx)).run()
    last = []
    # One BLAS thread: small matmuls on a shared 2-core machine only spin with more.
    with threadpool_limits(limits=1):
        trial()  # warm-up: SINR map, model files, numba
        timing = measure(lambda: last.append(trial()), repeats=1 if quick else 5, warmup=0)
    result = last[-1]
    return [row('ms-atcnn-run', RUN_UES, timing, seconds=timing['median_us'] * 1e-6,
                policy_seconds=float(np.sum(result.decision_runtimes_s)),
                decisions=int(result.interval_count), duration_s=RUN_DURATION_S,
                speed_mps=RUN_SPEED_MPS, mean_update_interval_s=result.mean_update_interval_s)]


def run(quick: bool = False) -> list:
    """All MSNN rows (shipped ``paper`` Type-I model; its weights do not change speed)."""
    from hlwnet_ros.learning.msnn_inference import MsnnSet
    model = MsnnSet.load('paper').models[1]
    rows = _numpy_rows(model, quick)
    if have_torch('msnn'):
        rows += _torch_rows(model, quick)
    try:
        rows += _engine_row(quick)
    except ImportError as exc:  # the engine is optional for the inference rows
        print(f'bench msnn: skipping ms-atcnn-run ({exc})', file=sys.stderr)
    return rows
