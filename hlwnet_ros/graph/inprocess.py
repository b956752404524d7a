"""The composed graph run inside the calling process (for sweeps of many short runs).

:func:`run_here` is ``hlwnet run --compose`` without the child process: the same nodes
(:func:`~.compose.build_nodes`), messages, QoS and lockstep protocol over Cyclone DDS, the
same params file and ``summary.json``, but no interpreter start-up, no imports and no
discovery wait outside the graph (room_sim holds step 0 until every endpoint matched), so
a sweep of dozens of runs (``hlwnet experiment signalling``) pays those once. A lockstep
run gives the same numbers either way (it is deterministic given the seed). The DDS
domain is the caller's ``ROS_DOMAIN_ID``.
"""

import json
from pathlib import Path

from hlwnet_ros.errors import HlwnetError
from hlwnet_ros.graph.orchestrator import MODE_KEYS, RunOptions, _warm_map, write_params


def run_here(cfg, opts: RunOptions) -> dict:
    """Run ``cfg`` (one trial) as a composed graph in this process; return its summary.

    The summary is the recorder's ``summary.json`` with ``graph.room_sim`` (the simulator's
    report) and the mode's figures added, as :func:`~.orchestrator.run_graph` writes it.

    Raises:
        HlwnetError: the graph failed (a node raised, or no summary was written).
    """
    from hlwnet_ros.graph.compose import build_nodes
    from hlwnet_ros.nodes.process import run_nodes
    from hlwnet_ros.output_folder import claim_run_folder
    out = claim_run_folder(opts.out_dir, overwrite=opts.overwrite)
    params_file = out / 'params.yaml'
    write_params(cfg, opts, params_file)
    _warm_map(cfg)
    argv = ['--ros-args', '--params-file', str(params_file), '--log-level', 'warn']
    code = run_nodes(lambda: build_nodes(argv), name='hlwnet_compose')
    summary, sim = _read(out / 'summary.json'), _read(out / 'room_sim.json')
    if code != 0 or summary is None or sim is None:
        raise HlwnetError(f'the in-process graph run in {out} failed (exit code {code}, '
                          f'summary {"written" if summary else "missing"})')
    graph = summary.setdefault('graph', {})
    graph.update({key: sim.get(key) for key in MODE_KEYS}, room_sim=sim, compose=True,
                 mode=opts.mode, signalling_delay_ms=opts.signalling_delay_s * 1e3,
                 signalling_jitter_ms=opts.signalling_jitter_s * 1e3)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    return summary


def _read(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
