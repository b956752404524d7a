"""Realtime mode: the wall clock paces the graph; decisions land when their messages arrive.

Real Cyclone DDS on loopback, a domain per test; short runs with few UEs. Wall-clock speed
is not asserted (the machine is shared): only that the run is paced, reports its figures,
records a readable bag, and that the agents' decisions took effect (handovers happened).
"""

import json
import os
import signal
import threading

import pytest

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.cli.main import main as hlwnet
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.orchestrator import EXIT_DEGRADED, RunOptions, run_graph
from hlwnet_ros.scenario import PRESETS, load_scenario

from graph_checks import kill_at_step, open_with_rosbags

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""

REALTIME_KEYS = ('mode', 'rtf_target', 'rtf_achieved', 'late_steps', 'late_step_fraction',
                 'ue_steps_skipped')


def assert_realtime_summary(summary, n_steps, rtf=1.0):
    graph = summary['graph']
    assert set(REALTIME_KEYS) <= set(graph), set(REALTIME_KEYS) - set(graph)
    assert graph['mode'] == 'realtime' and graph['rtf_target'] == rtf
    assert 0 < graph['rtf_achieved'] <= rtf * 1.01
    assert 0 <= graph['late_steps'] <= n_steps
    assert graph['late_step_fraction'] == pytest.approx(graph['late_steps'] / n_steps)
    assert graph['ue_steps_skipped'] >= 0 and graph['steps_recorded'] == n_steps
    assert graph['complete'] and summary['lost_messages'] == 0
    room = graph['room_sim']  # the clock started once every UE was attached
    assert room['association_wait_s'] >= 0 and room['begin_lag_ms']['p50'] is not None
    # the pacer's threads went under SCHED_FIFO where this machine allows it
    assert room['scheduling'] == 'SCHED_FIFO' if fifo_allowed() else \
        room['scheduling'].startswith('normal (')


def log_errors(out):
    """Lines of the run's node logs that tell of an exception or a FATAL log entry."""
    return [line for log in sorted((out / 'logs').glob('*.log'))
            for line in log.read_text().splitlines() if 'Traceback' in line or 'FATAL' in line]


def fifo_allowed() -> bool:
    """Whether a thread of this process may be put under SCHED_FIFO (tried on a helper)."""
    result = []

    def probe():
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
            result.append(True)
        except OSError:
            result.append(False)
    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return result[0]


def test_composed_realtime_run_with_a_backhaul_delay(domain, tmp_path):
    """MS-ATCNN, 6 UEs, 2 s at rtf 1, 20 ms delay: paced, a bag, handovers that waited."""
    msnn = placeholder_msnn(tmp_path / 'msnn', PRESETS['ji2024'])
    cfg = RunConfig(policy='ms-atcnn', ues=6, speed_mps=5.0, duration_s=2.0, seed=2,
                    policy_options={'msnn_models': str(msnn)})
    out = tmp_path / 'run'
    outcome = run_graph(cfg, RunOptions(out_dir=str(out), compose=True, mode='realtime',
                                        signalling_delay_s=0.02), log=lambda t: None)
    assert outcome.exit_code == 0, outcome.message
    summary = json.loads((out / 'summary.json').read_text())
    assert_realtime_summary(summary, 200)
    # paced by the wall clock, not faster: the simulator's own first-to-last-step wall time
    # (the orchestrator's run_s starts when its probe has seen the graph, which on a loaded
    # host can be after the composed simulator began)
    assert summary['graph']['room_sim']['lockstep_wall_s'] >= 2.0 * 0.95
    assert summary['handovers']['total'] > 0 and summary['signalling_attempts'] > 0
    wall = summary['signalling_latency_ms']
    # the AP commits 20 ms of wall clock after the request; the UE acts on it then
    assert wall['admit']['p50'] == pytest.approx(20.0, abs=0.5)
    assert wall['end_to_end']['p50'] >= 20.0
    assert summary['signalling_latency_sim_ms']['end_to_end']['p50'] >= 10.0
    assert open_with_rosbags(out) == summary['messages']
    assert summary['graph']['room_sim']['effect_mismatches'] == 0  # not compared: realtime
    assert hlwnet(['replay', str(out), '--check']) == 0  # the bag has what the summary has


def test_separate_processes_in_realtime(domain, tmp_path):
    """SSS every 50 ms on a five-AP room, 3 UEs, one process per node: decisions landed."""
    cfg = RunConfig(policy='sss', interval_s=0.05, ues=3, speed_mps=5.0, duration_s=2.0,
                    seed=2, scenario=load_scenario('ji2024', ['lifi_grid=2']))
    out = tmp_path / 'run'
    outcome = run_graph(cfg, RunOptions(out_dir=str(out), mode='realtime'),
                        log=lambda t: None)
    assert outcome.exit_code == 0, outcome.message
    summary = outcome.summary
    assert_realtime_summary(summary, 200)
    assert summary['graph']['processes'] == 11  # with the visualizer
    assert summary['handovers']['total'] > 0
    # agents sleep between updates: every 5th step is due, 40 per UE, none may be slept over
    # (a late wake-up only delays an update: its steps add to ue_steps_skipped)
    assert summary['graph']['live']['feedback_messages'] >= 0.5 * 3 * 40
    assert open_with_rosbags(out) == summary['messages']
    params = (out / 'params.yaml').read_text()
    assert 'mode: realtime' in params and 'use_sim_time: false' in params
    # stopped with SIGINT, nothing raised on the way out: it once became a KeyboardInterrupt
    # inside a timer callback, which rclpy's EventsExecutor logged as FATAL in each node's log
    assert log_errors(out) == []
    assert all(n['exit_code'] == 0 for n in summary['graph']['nodes'].values())


def test_a_controller_run_graph_in_realtime_hands_over(domain, tmp_path):
    """GT every 0.1 s, 4 UEs, composed: each assignment is echoed and its handovers signalled.

    A realtime agent applies an assignment as it arrives (ue_realtime.rt_on_assignment); a
    name left behind by a refactor once made that raise after the echo, so the handovers
    never went out while the feedback did.
    """
    cfg = RunConfig(policy='gt', interval_s=0.1, ues=4, speed_mps=5.0, duration_s=2.0,
                    seed=3)
    out = tmp_path / 'run'
    outcome = run_graph(cfg, RunOptions(out_dir=str(out), compose=True, mode='realtime'),
                        log=lambda t: None)
    assert outcome.exit_code == 0, outcome.message
    summary = outcome.summary
    assert_realtime_summary(summary, 200)
    assert summary['graph']['live']['feedback_messages'] >= 0.5 * 4 * 20  # 20 assignments
    assert summary['signalling_attempts'] > 0 and summary['handovers']['total'] > 0
    assert log_errors(out) == []
    assert all(n['exit_code'] == 0 for n in summary['graph']['nodes'].values())


def test_a_silent_node_in_realtime_is_lost_and_the_run_degraded(domain, tmp_path):
    """ue_1 gets SIGKILL at step 30: declared lost after --step-timeout, exit code 3."""
    state = {}

    arm = kill_at_step(state, 'ue_1', 30, signal.SIGKILL, flag='killed')
    cfg = RunConfig(policy='sss-ttt', ues=2, duration_s=3.0, seed=2,
                    scenario=load_scenario('ji2024', ['lifi_grid=1']))
    opts = RunOptions(out_dir=str(tmp_path), mode='realtime', step_timeout_s=1.0,
                      on_discovered=arm, adjust_processes=lambda procs: state.update(
                          procs=procs))
    outcome = run_graph(cfg, opts, log=lambda t: None)
    assert state.get('killed')
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    graph = outcome.summary['graph']
    assert graph['nodes_lost'] == ['ue_1'] and graph['room_sim']['lost']['ue_1'] >= 30
    assert graph['steps_recorded'] == 300 and 'ue_1' in outcome.message


def test_the_realtime_bench_row_reports_the_pace_and_the_handover_latency(domain):
    """``hlwnet bench graph``'s realtime row on a tiny graph: its figures are there."""
    from hlwnet_ros.bench.graph import realtime_row
    row = realtime_row('graph-realtime', False, {'ues': 4, 'duration_s': 2.0}, quick=True)
    assert row['exit_code'] == 0, row['message']
    assert row['processes'] == 4 + 17 + 3 and row['steps'] == 200
    assert 0 < row['rtf_achieved'] <= 1.01 and 0 <= row['late_step_fraction'] <= 1
    assert row['scheduling'] == 'SCHED_FIFO' if fifo_allowed() else \
        row['scheduling'].startswith('normal (')
    assert set(row['cpu_cores_by_kind']) >= {'room_sim', 'access_point', 'ue_agent'}
    if row['handovers']:  # 4 UEs at 5 m/s over 2 s nearly always hand over
        assert 0 < row['handover_e2e_p50_ms'] <= row['handover_e2e_p99_ms']
