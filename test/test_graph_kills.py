"""A SIGKILL of each node kind the other fault tests leave out.

An AP, the controller, the recorder, the visualizer (room_sim: test_graph_simulator_lost;
a UE agent: test_graph_faults).
What the user gets is checked: the killed node named, exit code 3, and a summary that
says what happened. Two-AP room (``lifi_grid=1``), two UEs, three seconds of simulated
time (at one second a fast backend could run all 100 steps before the probe that kills at
step 10 had matched the throughput topic), one process per node over real DDS on
loopback, on the default backend (the handling is the orchestrator's and room_sim's, the
same on both).
"""

import json
import signal

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.orchestrator import EXIT_DEGRADED, RunOptions, run_graph
from hlwnet_ros.graph.simulator_lost import METRIC_KEYS
from hlwnet_ros.nodes import topics
from hlwnet_ros.scenario import load_scenario

from graph_checks import kill_at_step

SMALL = load_scenario('ji2024', ['lifi_grid=1'])
STEP_TIMEOUT_S = 2.0
DURATION_S = 3.0


def _run(tmp_path, name, cfg=None, markers=False, at_step=10):
    state = {}
    cfg = cfg or RunConfig(policy='sss-ttt', ues=2, duration_s=DURATION_S, seed=4,
                           scenario=SMALL)
    opts = RunOptions(out_dir=str(tmp_path), step_timeout_s=STEP_TIMEOUT_S, markers=markers,
                      on_discovered=kill_at_step(state, name, at_step, signal.SIGKILL),
                      adjust_processes=lambda procs: state.update(procs=procs))
    outcome = run_graph(cfg, opts, log=lambda text: None)
    assert state.get(name), f'the kill of {name} never happened'
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    assert name in outcome.message, outcome.message
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['graph']['nodes'][name]['exit_code'] == -signal.SIGKILL
    return outcome, summary


def test_a_killed_access_point_is_named_and_the_run_goes_on(domain, tmp_path):
    """ap_1 SIGKILL at step 10: declared lost by room_sim, the run ends with its metrics."""
    _, summary = _run(tmp_path, 'ap_1')
    graph = summary['graph']
    assert graph['nodes_lost'] == ['ap_1'] and list(graph['room_sim']['lost']) == ['ap_1']
    assert graph['room_sim']['lost']['ap_1'] >= 10 and graph['steps_recorded'] == 300
    assert summary['throughput_mbps'] is not None  # the UEs served by the LiFi AP go on


def test_a_killed_controller_is_named_first(domain, tmp_path):
    """lb_controller (gt, --interval 0.1) SIGKILL at step 10: declared lost, exit 3.

    Its agents wait half the step timeout for the next assignment, then keep their hosts
    and go on: only the controller is lost.
    """
    # one second: after the kill every controlled step waits half the step timeout, and
    # those waits, not the probe, are the slow part of this run
    cfg = RunConfig(policy='gt', interval_s=0.1, ues=2, duration_s=1.0, seed=4,
                    scenario=SMALL)
    _, summary = _run(tmp_path, topics.CONTROLLER_NODE, cfg)
    lost = summary['graph']['room_sim']['lost']
    assert topics.CONTROLLER_NODE in summary['graph']['nodes_lost']
    assert list(lost) == [topics.CONTROLLER_NODE] and lost[topics.CONTROLLER_NODE] >= 10
    assert summary['graph']['room_sim']['steps_served'] == cfg.n_steps


def test_a_killed_recorder_stops_the_run_with_no_metrics(domain, tmp_path):
    """metrics_recorder SIGKILL at step 10: the graph stops, exit 3, the salvage named."""
    from hlwnet_ros.cli.main import main
    outcome, summary = _run(tmp_path, topics.RECORDER_NODE)
    graph = summary['graph']
    assert graph['complete'] is False and graph['nodes_lost'] == [topics.RECORDER_NODE]
    assert 'metrics_recorder exited with code -9' in graph['missing'][0]
    assert 'hlwnet bag recover' in outcome.message
    assert all(summary[key] is None for key in METRIC_KEYS)
    assert all(n['stopped_by'] for name, n in graph['nodes'].items()
               if name != topics.RECORDER_NODE)  # the others were stopped, not left running
    # what was written before the kill is salvaged
    assert main(['bag', 'recover', str(tmp_path)]) == 0
    from hlwnet_ros.bags.reader import BagReader
    with BagReader(tmp_path.parent / f'{tmp_path.name}_recovered') as bag:
        assert bag.message_count > 0


def test_a_killed_visualizer_is_named(domain, tmp_path):
    """The visualizer (on by default) SIGKILL at step 10: named, exit 3, the bag says so."""
    _, summary = _run(tmp_path, topics.VISUALIZER_NODE, markers=True)
    graph = summary['graph']
    assert graph['nodes_lost'] == [topics.VISUALIZER_NODE]
    assert graph['missing'] == ['the marker frame of the last step']
    assert summary['throughput_mbps'] is not None  # the graph itself was not touched
