"""The graph with one process per node: equality, a node that never comes up, a lost node.

Real Cyclone DDS on loopback, a domain per test. A two-AP room (``lifi_grid=1``) keeps
the process count small (start-up, not the lockstep, dominates the cost); the 17-AP
graph with 6 UEs and the 20-UE graph are compared with the engine in
``test_graph_equality.py``.
"""

import signal
import sys

import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.graph import orchestrator
from hlwnet_ros.graph.orchestrator import EXIT_DEGRADED, EXIT_FAILED, RunOptions, run_graph
from hlwnet_ros.scenario import load_scenario

from graph_checks import bag_problems, kill_at_step

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""

SMALL = load_scenario('ji2024', ['lifi_grid=1'])


def test_separate_processes_equal_the_engine(domain, tmp_path):
    """GT on a two-AP room, 4 UEs: ten processes, the controller and visualizer among them."""
    cfg = RunConfig(policy='gt', interval_s=0.1, ues=4, speed_mps=3.0, duration_s=1.0,
                    seed=21, scenario=SMALL)
    outcome = run_graph(cfg, RunOptions(out_dir=str(tmp_path / 'run')), log=lambda t: None)
    assert outcome.exit_code == 0, outcome.message
    assert differences(outcome.summary, engine_summary(cfg)) == []
    graph = outcome.summary['graph']
    assert graph['processes'] == 10 and set(graph['rss_mb_by_kind']) == {
        'room_sim', 'access_point', 'ue_agent', 'lb_controller', 'metrics_recorder',
        'visualizer'}
    for kind, mem in graph['rss_mb_by_kind'].items():  # shared library pages split: PSS
        assert 0 < mem['max_private_mb'] <= mem['max_pss_mb'] <= mem['max_mb'], (kind, mem)
    assert all(n['exit_code'] == 0 for n in graph['nodes'].values())
    assert (tmp_path / 'run' / 'logs' / 'ue_3.log').is_file()
    assert bag_problems(tmp_path / 'run', cfg.n_steps, cfg.scenario.step_s) == []


def _small(policy='sss-ttt', ues=1, duration=1.0):
    return RunConfig(policy=policy, ues=ues, duration_s=duration, seed=2, scenario=SMALL)


def test_the_orchestrator_names_a_node_that_never_comes_up(domain, tmp_path):
    """A process that runs but creates no node: the discovery timeout names it."""
    def silence_ue0(procs):
        ue = next(p for p in procs if p.name == 'ue_0')
        ue.command = [sys.executable, '-c', 'import time; time.sleep(120)']
    outcome = run_graph(_small(), RunOptions(out_dir=str(tmp_path), discovery_timeout_s=8.0,
                                             adjust_processes=silence_ue0),
                        log=lambda t: None)
    assert outcome.exit_code == EXIT_FAILED
    assert 'not discovered within 8 s' in outcome.message and 'node /ue_0' in outcome.message
    assert 'node /ap_0' not in outcome.message
    assert all(not p.alive for p in outcome.processes)


@pytest.mark.parametrize('compose', [True, False], ids=['composed', 'processes'])
def test_a_graph_that_ends_before_the_probe_sees_it_is_a_run(domain, tmp_path, monkeypatch,
                                                             compose):
    """The nodes step once they see each other, not once the orchestrator does.

    A short composed run once ended before the orchestrator's cross-process discovery
    (CI, rclpy): a probe that never sees one expected entity stands in for that race.
    """
    def one_more_node(shape):
        expect = real_expectations(shape)
        return dict(expect, nodes=list(expect['nodes']) + ['/never_seen'])
    real_expectations = orchestrator.expectations
    monkeypatch.setattr(orchestrator, 'expectations', one_more_node)
    outcome = run_graph(_small(), RunOptions(out_dir=str(tmp_path), compose=compose,
                                             discovery_timeout_s=120.0),
                        log=lambda t: None)
    assert outcome.exit_code == 0, outcome.message
    assert outcome.summary['graph']['complete']


def test_a_node_with_a_bad_parameter_exits_with_a_clear_message(domain, tmp_path):
    """ue_id out of range: the node exits 2 naming the parameter; the run reports it."""
    def bad_id(procs):
        next(p for p in procs if p.name == 'ue_0').command += ['-p', 'ue_id:=7']
    outcome = run_graph(_small(), RunOptions(out_dir=str(tmp_path), adjust_processes=bad_id),
                        log=lambda t: None)
    assert outcome.exit_code == EXIT_FAILED
    assert 'node ue_0 exited with code 2' in outcome.message
    assert 'parameter ue_id = 7 is not a valid UE index' in outcome.message


def test_a_lost_agent_makes_a_degraded_run(domain, tmp_path):
    """ue_1 is killed mid-run: it is declared lost, the run completes, exit code 3."""
    state = {}

    arm = kill_at_step(state, 'ue_1', 5, signal.SIGKILL, flag='killed')
    opts = RunOptions(out_dir=str(tmp_path), step_timeout_s=3.0, on_discovered=arm,
                      adjust_processes=lambda procs: state.update(procs=procs))
    # 3 s: at 1 s a fast backend could run all 100 steps before the probe matched
    outcome = run_graph(_small(ues=2, duration=3.0), opts, log=lambda t: None)
    assert state.get('killed')
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    graph = outcome.summary['graph']
    assert graph['nodes_lost'] == ['ue_1'] and graph['room_sim']['lost']['ue_1'] >= 5
    assert graph['steps_recorded'] == 300
