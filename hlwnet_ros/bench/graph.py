"""``hlwnet bench graph``: the MS-ATCNN node graph, lockstep and realtime.

Rows (``--quick``: small and short variants of each):

* ``graph-lockstep``: 50 UEs + 17 APs + room_sim + metrics_recorder (69 processes), 10 s
  at 5 m/s (1000 steps). It reports ``discovery_s`` (start of the processes to the whole
  graph matched), ``lockstep_wall_s`` (step 0 to the last step), ``steps_per_s``, the
  per-step wall time (``median_us`` ...) and ``rss_mb`` (peak RSS, max per node kind), with
  ``pss_mb`` and ``private_mb`` beside it (the same with the library pages every process
  shares split among them, and without them: what one more node costs).
  Targets on 2 cores: <= 60 s of lockstep for the full run, <= 80 MB RSS per UE agent.
* ``graph-realtime``: 20 UEs, one process per node, 30 s at rtf 1.0;
* ``graph-realtime-compose``: 50 UEs, every node in one process, 30 s at rtf 1.0;
* ``graph-markers``: what the markers cost: :data:`MARKER_PAIRS` interleaved pairs of the
  lockstep run with and without the ``visualizer`` (the order alternating within pairs),
  reporting the median over pairs of ``marker_cpu_share`` (the visualizer's CPU seconds of
  the lockstep phase over the whole graph's) and of ``graph_cpu_overhead`` (the graph's
  CPU with markers over without, minus 1: the cost in every other process too), and as
  ``median_us`` ... the visualizer's CPU per marker frame. Target: share <= 5 %.

A realtime row reports ``rtf_achieved``, ``late_step_fraction`` (steps whose work was not
done by their wall-clock deadline, :mod:`hlwnet_ros.nodes.realtime_pacing`), the handover
signalling end-to-end latency ``handover_e2e_p50_ms`` / ``_p99_ms`` (wall clock, initial
associations excluded), the UE steps skipped, the CPU seconds of the run per node kind, and
``scheduling`` (``SCHED_FIFO`` for the signalling threads, or why not: without the privilege
the legs are slower, :mod:`hlwnet_ros.nodes.priority`).
Targets: rtf 1.0 held with <= 1 % late steps; e2e p50 <= 2 ms, p99 <= 10 ms on loopback.

Without trained MSNN models in ``hlwnet_ros/models`` the runs use placeholder MSNNs (fixed
random weights, written to a temporary folder) so the graph's cost can still be measured;
the row says so (``msnn``).
"""

import tempfile
from pathlib import Path

FULL = {'ues': 50, 'duration_s': 10.0}
PAPER_RANGE = {'ues': 100, 'duration_s': 2.0}
"""The paper's largest network as a lockstep graph: 119 processes (the full run only). 2 s
(200 steps), not 10: on rclpy the 50-UE graph already takes ~0.34 s a step on 2 cores."""
PAPER_RANGE_STEP_TIMEOUT_S = 120.0
"""Its step timeout: step 0 (100 initial associations, each a first service call whose
client endpoints 118 other participants discover) outlasted the default 30 s on Cyclone."""
QUICK = {'ues': 6, 'duration_s': 1.0}
#: Realtime rows: (name, compose, full size, quick size).
REALTIME = (('graph-realtime', False, {'ues': 20, 'duration_s': 30.0},
             {'ues': 4, 'duration_s': 2.0}),
            ('graph-realtime-compose', True, {'ues': 50, 'duration_s': 30.0},
             {'ues': 10, 'duration_s': 2.0}))
SPEED_MPS = 5.0
RTF = 1.0
TARGET_LOCKSTEP_S = 60.0
TARGET_AGENT_RSS_MB = 80.0
TARGET_LATE_FRACTION = 0.01
TARGET_E2E_P50_MS, TARGET_E2E_P99_MS = 2.0, 10.0
MARKER_PAIRS = 3
LARGE_DISCOVERY_S, LARGE_RUN_S = 900.0, 3600.0
"""Discovery and run limits of the full-size lockstep rows (s)."""
TARGET_MARKER_SHARE = 0.05


def placeholder_msnn(folder, scenario) -> Path:
    """Write fixed-weight MSNN files for timing runs; return the folder.

    One file per AP type under every label criterion (the same weights), so the default
    criterion's file names are there whichever it is.
    """
    import numpy as np
    from hlwnet_ros.learning.model_files import save_model
    from hlwnet_ros.learning.msnn_labels import CRITERIA
    from hlwnet_ros.learning.msnn_features import FEATURES
    from hlwnet_ros.nodes.msnn_numpy import model_file
    rng = np.random.default_rng(2024)
    for ap_type in (1, 2, 3, 4):
        arrays = {'w1': rng.normal(0, 0.3, (16, 3)), 'b1': rng.normal(0, 0.3, 16),
                  'w2': rng.normal(0, 0.5, (4, 16)), 'b2': rng.normal(0, 0.3, 4),
                  'w3': rng.normal(0, 0.8, (1, 4)), 'b3': np.array([-1.0])}
        for criterion in CRITERIA:  # the same weights under each name
            meta = {'kind': 'msnn', 'scenario_hash': scenario.physics_hash(),
                    'scenario_name': scenario.name, 'criterion': criterion,
                    'ap_type': ap_type, 'features': list(FEATURES), 'output_scale_s': 2.0,
                    'min_interval_s': 0.01, 'max_interval_s': 2.0, 'placeholder': True}
            save_model(model_file(folder, criterion, ap_type), arrays, meta)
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


def run(quick: bool = False, compose: bool = False, backends=None) -> list:
    """The lockstep row and the two realtime rows per backend (see the module docstring).

    Args:
        quick: the small and short variants of each row.
        compose: the lockstep row with every node in one process.
        backends: ``'rclpy'``, ``'cyclonedds'`` or a sequence of them, each run in turn
            (rows named ``...[rclpy]``); ``None``: the process's own backend, rows unnamed.
    """
    from hlwnet_ros.middleware.backend import using
    if backends is None:
        return _rows(quick, compose)
    rows = []
    for name in [backends] if isinstance(backends, str) else backends:
        with using(name):
            for row in _rows(quick, compose):
                row['name'] += f'[{name}]'
                row['backend'] = name
                rows.append(row)
    return rows


def _rows(quick, compose) -> list:
    rows = [lockstep_row(quick, compose)]
    for name, composed, full, small in REALTIME:
        rows.append(realtime_row(name, composed, small if quick else full, quick))
    rows.append(marker_cost_row(quick))
    if not quick:
        rows.append(lockstep_row(compose=compose, size=PAPER_RANGE, name='graph-lockstep-100'))
    return rows


def _graph_run(size: dict, compare: bool = False, **opts):
    """One MS-ATCNN graph run of ``size``; ``(cfg, outcome, msnn)``.

    ``compare``: also run the engine on the same trial and put what differs (an empty list
    when the lockstep graph equals it) in ``outcome.summary['engine_differences']``.
    """
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
    from hlwnet_ros.scenario import PRESETS
    with tempfile.TemporaryDirectory(prefix='hlwnet-bench-graph-') as tmp:
        options, msnn = _msnn_options(PRESETS['ji2024'], Path(tmp) / 'msnn')
        cfg = RunConfig(policy='ms-atcnn', ues=size['ues'], speed_mps=SPEED_MPS,
                        duration_s=size['duration_s'], seed=1, policy_options=options)
        outcome = run_graph(cfg, RunOptions(out_dir=str(Path(tmp) / 'run'), **opts),
                            log=lambda text: None)
        if compare and outcome.summary is not None:
            from hlwnet_ros.graph.equality import differences, engine_summary
            outcome.summary['engine_differences'] = differences(outcome.summary,
                                                                engine_summary(cfg))
    return cfg, outcome, msnn


def _common(name, cfg, outcome, msnn) -> dict:
    graph = (outcome.summary or {}).get('graph', {})
    sim = graph.get('room_sim') or {}
    step_us = sim.get('step_wall_us') or {}
    latency = (outcome.summary or {}).get('signalling_latency_ms', {}).get('end_to_end', {})
    memory = graph.get('rss_mb_by_kind', {})
    return {
        'name': name, 'ues': cfg.ues,
        'median_us': step_us.get('median') or float('nan'),
        'min_us': step_us.get('min') or float('nan'),
        'max_us': step_us.get('max') or float('nan'),
        'exit_code': outcome.exit_code, 'message': outcome.message,
        'processes': graph.get('processes'), 'steps': cfg.n_steps, 'msnn': msnn,
        'discovery_s': graph.get('discovery_s'), 'run_wall_s': graph.get('lockstep_wall_s'),
        'steps_per_s': graph.get('steps_per_s'),
        'rss_mb': {kind: v['max_mb'] for kind, v in memory.items()},
        'pss_mb': {kind: v.get('max_pss_mb') for kind, v in memory.items()},
        'private_mb': {kind: v.get('max_private_mb') for kind, v in memory.items()},
        'startup_cpu_s': graph.get('startup_cpu_s'), 'run_cpu_s': graph.get('run_cpu_s'),
        'run_cpu_s_by_kind': graph.get('run_cpu_s_by_kind'),
        'handover_e2e_p50_ms': latency.get('p50'), 'handover_e2e_p99_ms': latency.get('p99'),
        'handovers': (outcome.summary or {}).get('signalling_attempts'),
    }


def lockstep_row(quick: bool = False, compose: bool = False, size=None,
                 name: str = 'graph-lockstep') -> dict:
    """A lockstep row (keys ``lockstep_wall_s``, ``lockstep_cpu_s``...), 50 UEs by default.

    Its target applies to the 50-UE row only; ``size`` (``{'ues', 'duration_s'}``) gives
    another network, such as :data:`PAPER_RANGE`.
    """
    size = size or (QUICK if quick else FULL)
    # on rclpy the 50-UE graph took 88 s to discover and 373 s to run, the 100-UE one more:
    # the row measures them rather than ending at the CLI's defaults (120 s, 620 s)
    waits = {} if size is QUICK else {'discovery_timeout_s': LARGE_DISCOVERY_S,
                                      'run_timeout_s': LARGE_RUN_S}
    if size is PAPER_RANGE:  # 119 processes and the probe: one domain id's 120 participants
        waits.update(markers=False, step_timeout_s=PAPER_RANGE_STEP_TIMEOUT_S)
    cfg, outcome, msnn = _graph_run(size, compare=size is PAPER_RANGE, compose=compose,
                                    **waits)
    row = _common(name + ('-compose' if compose else ''), cfg, outcome, msnn)
    if size is PAPER_RANGE:
        row['engine_differences'] = (outcome.summary or {}).get('engine_differences')
    row.update(lockstep_wall_s=row['run_wall_s'], lockstep_cpu_s=row['run_cpu_s'],
               lockstep_cpu_s_by_kind=row['run_cpu_s_by_kind'],
               target_lockstep_s=TARGET_LOCKSTEP_S if size is FULL else None,
               target_agent_rss_mb=TARGET_AGENT_RSS_MB)
    return row


def realtime_row(name: str, compose: bool, size: dict, quick: bool = False) -> dict:
    """One realtime row: paced at :data:`RTF`, how well it held and how fast handovers were."""
    cfg, outcome, msnn = _graph_run(size, compose=compose, mode='realtime', rtf=RTF)
    row = _common(name, cfg, outcome, msnn)
    graph = (outcome.summary or {}).get('graph', {})
    wall = row['run_wall_s'] or float('nan')
    row.update(
        rtf_target=RTF, rtf_achieved=graph.get('rtf_achieved'),
        late_steps=graph.get('late_steps'), late_step_fraction=graph.get('late_step_fraction'),
        ue_steps_skipped=graph.get('ue_steps_skipped'),
        scheduling=(graph.get('room_sim') or {}).get('scheduling'),
        cpu_cores_by_kind={k: v / wall for k, v in (row['run_cpu_s_by_kind'] or {}).items()},
        target_late_fraction=None if quick else TARGET_LATE_FRACTION,
        target_e2e_p50_ms=TARGET_E2E_P50_MS, target_e2e_p99_ms=TARGET_E2E_P99_MS)
    return row


def marker_cost_row(quick: bool = False, pairs: int = None) -> dict:
    """The ``graph-markers`` row: interleaved pairs with and without the visualizer."""
    import statistics
    size = QUICK if quick else FULL
    pairs = pairs or (1 if quick else MARKER_PAIRS)
    measured = []
    for i in range(pairs):
        runs = {}
        for markers in ((True, False) if i % 2 == 0 else (False, True)):
            cfg, outcome, msnn = _graph_run(size, markers=markers)
            runs[markers] = outcome
        measured.append(_marker_pair(runs[True], runs[False]))
    ok = [p for p in measured if p['ok']]
    per_frame = [p['visualizer_us_per_frame'] for p in ok]
    row = {'name': 'graph-markers', 'ues': cfg.ues, 'steps': cfg.n_steps, 'msnn': msnn,
           'pairs': measured, 'exit_code': 0 if len(ok) == len(measured) else 1,
           'median_us': statistics.median(per_frame) if ok else float('nan'),
           'min_us': min(per_frame) if ok else float('nan'),
           'max_us': max(per_frame) if ok else float('nan'),
           'target_marker_cpu_share': TARGET_MARKER_SHARE}
    for key in ('marker_cpu_share', 'graph_cpu_overhead'):
        row[key] = statistics.median(p[key] for p in ok) if ok else None
    return row


def _marker_pair(with_markers, without) -> dict:
    """One pair's figures (``ok`` false when a run did not end cleanly)."""
    def graph(outcome):
        return (outcome.summary or {}).get('graph', {})
    ok = with_markers.exit_code == 0 and without.exit_code == 0
    on, off = graph(with_markers), graph(without)
    if not ok or not on.get('run_cpu_s') or not off.get('run_cpu_s'):
        return {'ok': False, 'messages': [with_markers.message, without.message]}
    vis = on['run_cpu_s_by_kind'].get('visualizer', 0.0)
    frames = with_markers.summary['messages_by_topic'].get('/hlwnet/markers', 0)
    return {'ok': True, 'cpu_with_s': on['run_cpu_s'], 'cpu_without_s': off['run_cpu_s'],
            'visualizer_cpu_s': vis, 'frames': frames,
            'marker_cpu_share': vis / on['run_cpu_s'],
            'graph_cpu_overhead': on['run_cpu_s'] / off['run_cpu_s'] - 1.0,
            'visualizer_us_per_frame': 1e6 * vis / frames if frames else float('nan'),
            'lockstep_wall_s': [on.get('lockstep_wall_s'), off.get('lockstep_wall_s')]}
