"""The node graph on real rclpy (Fast DDS from the venv's Jazzy wheels), separate processes.

Lockstep equality with the engine, as on the Cyclone backend (``test_graph_equality.py``
runs composed graphs on the default backend): throughput within 1e-9 relative, the same
handovers and update counts. Every node is its own rclpy process, started with the
environment of :func:`hlwnet_ros.middleware.ros_env.process_environment`.
"""

import pytest

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.middleware import backend
from hlwnet_ros.middleware.testing import use_backend
from hlwnet_ros.scenario import PRESETS

pytestmark = pytest.mark.skipif(not backend.rclpy_available(),
                                reason='the ROS 2 Jazzy wheels and hlwnet_msgs are not built '
                                       '(make venv)')


@pytest.fixture(scope='module')
def msnn_dir(tmp_path_factory):
    """Fixed-weight MSNNs with short intervals (as in test_graph_equality.py)."""
    return placeholder_msnn(tmp_path_factory.mktemp('msnn'), PRESETS['ji2024'])


@pytest.fixture
def on_rclpy(domain, monkeypatch):
    """This test's graph (and the orchestrator's probe) on the rclpy backend."""
    use_backend(monkeypatch, 'rclpy')
    yield
    import hlwnet_ros.middleware as mw
    mw.shutdown()


def _run(cfg, out):
    outcome = run_graph(cfg, RunOptions(out_dir=str(out), step_timeout_s=30.0),
                        log=lambda text: None)
    assert outcome.exit_code == 0, outcome.message
    return outcome.summary


@pytest.mark.parametrize('policy, interval, seed, ues', [
    ('sss-ttt', None, 11, 6), ('gt', 0.2, 12, 6), ('ms-atcnn', None, 13, 6),
    ('ms-atcnn', None, 1, 20)])
def test_lockstep_graph_on_rclpy_equals_the_engine(on_rclpy, tmp_path, msnn_dir, policy,
                                                   interval, seed, ues):
    """Separate rclpy processes in lockstep: the summary is the engine's."""
    cfg = RunConfig(policy=policy, interval_s=interval, ues=ues, speed_mps=3.0 if ues == 6
                    else 5.0, duration_s=2.0 if ues == 6 else 1.0, seed=seed,
                    policy_options={'msnn_models': str(msnn_dir)})
    summary = _run(cfg, tmp_path / 'run')
    assert differences(summary, engine_summary(cfg)) == []
    graph = summary['graph']
    assert graph['middleware']['backend'] == 'rclpy'
    assert graph['middleware']['rmw'] == 'rmw_fastrtps_cpp'
    assert graph['complete'] and not graph['nodes_lost']
    assert graph['processes'] == 17 + ues + 2 + (policy == 'gt')
    sim = graph['room_sim']
    assert sim['association_mismatches'] == sim['effect_mismatches'] == 0
