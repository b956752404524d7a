"""``hlwnet bench graph``: a lockstep MS-ATCNN run of the node graph, one process per node.

Full: 50 UEs + 17 APs + room_sim + metrics_recorder (69 processes), 10 s at 5 m/s
(1000 steps); ``--quick``: 6 UEs, 1 s. The row reports ``discovery_s`` (start of the
processes to the whole graph matched), ``lockstep_wall_s`` (step 0 to the last step),
``steps_per_s``, the per-step wall time (``median_us`` ...) and ``rss_mb`` (peak RSS, max
per node kind). Targets on 2 cores: <= 60 s of lockstep for the full run, <= 80 MB per
UE agent.

Without trained MSNN models in ``hlwnet_ros/models`` the run uses placeholder MSNNs (fixed
random weights, written to a temporary folder) so the graph's cost can still be measured;
the row says so (``msnn``).
"""

import tempfile
from pathlib import Path

FULL = {'ues': 50, 'duration_s': 10.0}
QUICK = {'ues': 6, 'duration_s': 1.0}
SPEED_MPS = 5.0
TARGET_LOCKSTEP_S = 60.0
TARGET_AGENT_RSS_MB = 80.0


def placeholder_msnn(folder, scenario) -> Path:
    """Write four fixed-weight MSNN files (one per AP type) for timing runs; return the folder."""
    import numpy as np
    from hlwnet_ros.learning.model_files import save_model
    from hlwnet_ros.learning.msnn_features import FEATURES
    from hlwnet_ros.nodes.msnn_numpy import model_file
    rng = np.random.default_rng(2024)
    for ap_type in (1, 2, 3, 4):
        arrays = {'w1': rng.normal(0, 0.3, (16, 3)), 'b1': rng.normal(0, 0.3, 16),
                  'w2': rng.normal(0, 0.5, (4, 16)), 'b2': rng.normal(0, 0.3, 4),
                  'w3': rng.normal(0, 0.8, (1, 4)), 'b3': np.array([-1.0])}
        meta = {'kind': 'msnn', 'scenario_hash': scenario.physics_hash(),
                'scenario_name': scenario.name, 'criterion': 'paper', 'ap_type': ap_type,
                'features': list(FEATURES), 'output_scale_s': 2.0, 'min_interval_s': 0.01,
                'max_interval_s': 2.0, 'placeholder': True}
        save_model(model_file(folder, 'paper', ap_type), arrays, meta)
    return Path(folder)


def _msnn_options(scenario, tmp) -> tuple:
    from hlwnet_ros.errors import ModelFileError
    from hlwnet_ros.nodes.msnn_numpy import PyMsnn
    try:
        for ap_type in (1, 2, 3, 4):
            PyMsnn.load('paper', ap_type, None, scenario)
        return {}, 'shipped'
    except ModelFileError:
        return {'msnn_models': str(placeholder_msnn(tmp, scenario))}, 'placeholder'


def run(quick: bool = False, compose: bool = False) -> list:
    """One benchmark row (see the module docstring)."""
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
    from hlwnet_ros.scenario import PRESETS
    size = QUICK if quick else FULL
    with tempfile.TemporaryDirectory(prefix='hlwnet-bench-graph-') as tmp:
        options, msnn = _msnn_options(PRESETS['ji2024'], Path(tmp) / 'msnn')
        cfg = RunConfig(policy='ms-atcnn', ues=size['ues'], speed_mps=SPEED_MPS,
                        duration_s=size['duration_s'], seed=1, policy_options=options)
        outcome = run_graph(cfg, RunOptions(out_dir=str(Path(tmp) / 'run'), compose=compose),
                            log=lambda text: None)
    graph = (outcome.summary or {}).get('graph', {})
    sim = graph.get('room_sim') or {}
    step_us = sim.get('step_wall_us') or {}
    rss = {kind: v['max_mb'] for kind, v in graph.get('rss_mb_by_kind', {}).items()}
    latency = (outcome.summary or {}).get('signalling_latency_ms', {}).get('end_to_end', {})
    return [{
        'name': 'graph-lockstep' + ('-compose' if compose else ''), 'ues': cfg.ues,
        'median_us': step_us.get('median') or float('nan'),
        'min_us': step_us.get('min') or float('nan'),
        'max_us': step_us.get('max') or float('nan'),
        'exit_code': outcome.exit_code, 'message': outcome.message,
        'processes': graph.get('processes'), 'steps': cfg.n_steps,
        'discovery_s': graph.get('discovery_s'), 'lockstep_wall_s': graph.get('lockstep_wall_s'),
        'steps_per_s': graph.get('steps_per_s'), 'rss_mb': rss, 'msnn': msnn,
        'startup_cpu_s': graph.get('startup_cpu_s'), 'lockstep_cpu_s': graph.get('run_cpu_s'),
        'lockstep_cpu_s_by_kind': graph.get('run_cpu_s_by_kind'),
        'target_lockstep_s': None if quick else TARGET_LOCKSTEP_S,
        'target_agent_rss_mb': TARGET_AGENT_RSS_MB,
        'handover_e2e_p50_ms': latency.get('p50'), 'handover_e2e_p99_ms': latency.get('p99'),
    }]
