"""Whether a graph run reproduces the engine (``hlwnet run`` against ``hlwnet simulate``).

With ``oracle`` condition information and ``ideal`` runtime lag the lockstep graph must
give the in-process engine's throughput and satisfaction to within
:data:`REL_TOLERANCE` (the APs' shares ``1/N_i`` multiply where the engine divides), and
exactly its handover and update counts.
"""

import math

import numpy as np

REL_TOLERANCE = 1e-9
EXACT = ('lb_executions_per_ue', 'mean_update_interval_s')
"""Counts (compared to 1e-12: they are sums of whole steps)."""
CLOSE = ('throughput_mbps', 'satisfaction')


def differences(graph_summary: dict, engine_summary: dict) -> list:
    """What differs between two ``hlwnet simulate``-style summaries (readable strings)."""
    out = []
    for key in CLOSE:
        a, b = graph_summary[key], engine_summary[key]
        if not math.isclose(a, b, rel_tol=REL_TOLERANCE, abs_tol=1e-12):
            out.append(f'{key}: graph {a!r}, engine {b!r}')
    a = np.asarray(graph_summary['per_ue_throughput_mbps'])
    b = np.asarray(engine_summary['per_ue_throughput_mbps'])
    if a.shape != b.shape or not np.allclose(a, b, rtol=REL_TOLERANCE, atol=1e-12):
        out.append('per_ue_throughput_mbps differ')
    for kind in ('hho', 'vho'):
        if graph_summary['handovers'][kind] != engine_summary['handovers'][kind]:
            out.append(f'handovers {kind}: graph {graph_summary["handovers"][kind]}, '
                       f'engine {engine_summary["handovers"][kind]}')
    for key in EXACT:
        a, b = graph_summary[key], engine_summary[key]
        same = a == b or (a is not None and b is not None and math.isclose(a, b, rel_tol=1e-12))
        if not same:
            out.append(f'{key}: graph {a!r}, engine {b!r}')
    return out


def engine_summary(cfg) -> dict:
    """``hlwnet simulate``'s JSON of ``cfg`` (one trial, in this process)."""
    from hlwnet_ros.engine.trials import simulate
    return simulate(cfg.replace(trials=1), workers=1)
