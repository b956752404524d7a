"""The node graph on real rclpy (Fast DDS from the venv's Jazzy wheels), separate processes.

Lockstep equality with the engine, as on the Cyclone backend (``test_graph_equality.py``
runs composed graphs on the default backend): throughput within 1e-9 relative, the same
handovers and update counts. Each run is ``HLWNET_MIDDLEWARE=rclpy hlwnet run`` in a fresh
process, as a user starts it: every node its own rclpy process with the environment of
:func:`hlwnet_ros.middleware.ros_env.process_environment` (Fast DDS reads its discovery
profile once per process, so a graph above 32 participants is not joined from a process
that already ran a smaller one).
"""

import json
import os
import subprocess
import sys

import pytest

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.middleware import backend
from hlwnet_ros.scenario import PRESETS

from graph_checks import bag_problems

pytestmark = pytest.mark.skipif(not backend.rclpy_available(),
                                reason='the ROS 2 Jazzy wheels and hlwnet_msgs are not built '
                                       '(make venv)')


@pytest.fixture(scope='module')
def msnn_dir(tmp_path_factory):
    """Fixed-weight MSNNs with short intervals (as in test_graph_equality.py)."""
    return placeholder_msnn(tmp_path_factory.mktemp('msnn'), PRESETS['ji2024'])


def run_on_rclpy(cfg, out, domain):
    """``hlwnet run`` of ``cfg`` on rclpy in its own process; its summary.json."""
    cmd = [sys.executable, '-m', 'hlwnet_ros', 'run', '--policy', cfg.policy,
           '--ues', str(cfg.ues), '--speed', str(cfg.speed_mps), '--duration',
           str(cfg.duration_s), '--seed', str(cfg.seed), '--step-timeout', '30',
           '--out', str(out), '--quiet']
    if cfg.interval_s is not None:
        cmd += ['--interval', str(cfg.interval_s)]
    for key, value in cfg.policy_options.items():
        cmd += ['--option', f'{key}={value}']
    env = dict(os.environ, HLWNET_MIDDLEWARE='rclpy', ROS_DOMAIN_ID=str(domain))
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return json.loads((out / 'summary.json').read_text())


def node_warnings(out, most=30) -> str:
    """The warnings and errors in a run's node logs (what explains a diverging run)."""
    lines = [f'{log.stem}: {line}' for log in sorted((out / 'logs').glob('*.log'))
             for line in log.read_text(errors='replace').splitlines()
             if line.startswith(('[WARN]', '[ERROR]'))]
    return '\n'.join(lines[:most]) or 'no warnings in the node logs'


@pytest.mark.parametrize('policy, interval, seed, ues', [
    ('sss-ttt', None, 11, 6), ('gt', 0.2, 12, 6), ('ms-atcnn', None, 13, 6),
    ('ms-atcnn', None, 1, 20)])
def test_lockstep_graph_on_rclpy_equals_the_engine(domain, tmp_path, msnn_dir, policy,
                                                   interval, seed, ues):
    """Separate rclpy processes in lockstep: the summary is the engine's."""
    cfg = RunConfig(policy=policy, interval_s=interval, ues=ues, speed_mps=3.0 if ues == 6
                    else 5.0, duration_s=2.0 if ues == 6 else 1.0, seed=seed,
                    policy_options={'msnn_models': str(msnn_dir)}
                    if policy == 'ms-atcnn' else {})
    summary = run_on_rclpy(cfg, tmp_path / 'run', domain)
    assert differences(summary, engine_summary(cfg)) == [], node_warnings(tmp_path / 'run')
    graph = summary['graph']
    assert graph['middleware']['backend'] == 'rclpy'
    assert graph['middleware']['rmw'] == 'rmw_fastrtps_cpp'
    assert graph['complete'] and not graph['nodes_lost']
    assert graph['processes'] == 17 + ues + 3 + (policy == 'gt')  # with the visualizer
    # the visualizer on rosidl classes: a frame every 10 steps and at the last step
    assert summary['messages_by_topic']['/hlwnet/markers'] >= cfg.n_steps // 10 + 1
    assert summary['messages_by_topic']['/hlwnet/satisfaction'] == cfg.n_steps
    sim = graph['room_sim']
    assert sim['association_mismatches'] == sim['effect_mismatches'] == 0
    # the bag: every step's /clock, the final Metrics, rclpy's own introspection events
    assert bag_problems(tmp_path / 'run', cfg.n_steps, cfg.scenario.step_s) == []
    assert summary['lost_messages'] == 0
    if 17 + ues + 3 + 1 > 32:  # past what Fast DDS's LOCALHOST holds: the loopback profile
        assert (tmp_path / 'run' / 'dds' / 'fastdds_loopback.xml').is_file()
