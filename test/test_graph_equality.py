"""Lockstep graph == engine: same seed and policy give the engine's numbers.

Composed graphs (every node in one process, still over Cyclone DDS on loopback, so the
messages, QoS and the lockstep protocol are the multi-process ones); the multi-process
graph is exercised in ``test_graph_processes.py``. Oracle condition information, ideal
runtime lag: throughput within 1e-9 relative, handovers and update counts exact.
"""

import pytest

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.scenario import PRESETS

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""

CASES = [('sss-ttt', None, 11), ('gt', 0.2, 12), ('ms-atcnn', None, 13)]
"""(policy, interval, seed): the issue's three policies."""


@pytest.fixture(scope='module')
def msnn_dir(tmp_path_factory):
    """Fixed-weight MSNNs with short intervals: many MS-ATCNN updates.

    The same files serve the engine and the graph; the shipped models mostly answer about
    a second, which would leave few updates in a 2 s run.
    """
    return placeholder_msnn(tmp_path_factory.mktemp('msnn'), PRESETS['ji2024'])


def _run(cfg, out, markers=True):
    outcome = run_graph(cfg, RunOptions(out_dir=str(out), compose=True, step_timeout_s=20.0,
                                        markers=markers),
                        log=lambda text: None)
    assert outcome.exit_code == 0, outcome.message
    return outcome.summary


@pytest.mark.parametrize('policy, interval, seed', CASES)
def test_lockstep_graph_equals_the_engine(domain, tmp_path, msnn_dir, policy, interval, seed):
    """6 UEs over 2 s at 3 m/s: the summary is the engine's (gt without the markers)."""
    cfg = RunConfig(policy=policy, interval_s=interval, ues=6, speed_mps=3.0, duration_s=2.0,
                    seed=seed, policy_options={'msnn_models': str(msnn_dir)}
                    if policy == 'ms-atcnn' else {})
    summary = _run(cfg, tmp_path / 'run', markers=policy != 'gt')
    assert differences(summary, engine_summary(cfg)) == []
    graph = summary['graph']
    assert graph['complete'] and graph['steps_recorded'] == 200 and not graph['nodes_lost']
    sim = graph['room_sim']
    assert sim['association_mismatches'] == sim['effect_mismatches'] == 0
    assert sim['schedule_mismatches'] == 0
    if policy != 'gt':  # decisions counted per UE update: one feedback message each
        assert graph['live']['feedback_messages'] == summary['lb_executions_per_ue'] * 6


def test_twenty_ues_with_ms_atcnn_equal_the_engine(domain, tmp_path, msnn_dir):
    """The done-criterion size: 20 UEs (ATCNN condition sets of 20, MSNN via the APs)."""
    cfg = RunConfig(policy='ms-atcnn', ues=20, speed_mps=5.0, duration_s=1.0, seed=1,
                    policy_options={'msnn_models': str(msnn_dir)})
    summary = _run(cfg, tmp_path / 'run')
    assert differences(summary, engine_summary(cfg)) == []
    assert summary['handovers']['total'] > 0


def test_last_reported_information_equals_the_engine(domain, tmp_path):
    """Agents decide on the others' last feedback (their own UeFeedback messages)."""
    cfg = RunConfig(policy='ms-atcnn', ues=6, speed_mps=5.0, duration_s=2.0, seed=6,
                    condition_info='last-reported')
    engine = engine_summary(cfg)
    oracle = engine_summary(cfg.replace(condition_info='oracle'))
    assert engine['throughput_mbps'] != oracle['throughput_mbps']  # the case is not moot
    assert differences(_run(cfg, tmp_path / 'run'), engine) == []
