"""Runtime lag in the graph: with the authors' (deterministic) runtimes it equals the engine.

With ``--runtime-lag ji2024`` a decision takes effect whole steps after its snapshot; the
agents signal the handover at that step and room_sim lands it then.
"""

import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.middleware.testing import isolate


@pytest.mark.parametrize('policy, interval', [('ms-atcnn', None), ('gt', 0.2)])
def test_ji2024_lag_equals_the_engine(monkeypatch, request, tmp_path, policy, interval):
    """MS-ATCNN lags 1 step (2.164 ms), GT 2 steps (15.1 ms): signalled at the effect step."""
    isolate(monkeypatch, request.node.name)
    cfg = RunConfig(policy=policy, interval_s=interval, ues=6, speed_mps=5.0, duration_s=2.0,
                    seed=8, runtime_lag='ji2024')
    outcome = run_graph(cfg, RunOptions(out_dir=str(tmp_path), compose=True),
                        log=lambda text: None)
    assert outcome.exit_code == 0, outcome.message
    engine = engine_summary(cfg)
    assert engine['throughput_mbps'] != engine_summary(cfg.replace(runtime_lag='ideal'))[
        'throughput_mbps']
    assert differences(outcome.summary, engine) == []
    sim = outcome.summary['graph']['room_sim']
    assert sim['association_mismatches'] == sim['effect_mismatches'] == 0
