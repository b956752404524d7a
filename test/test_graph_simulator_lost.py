"""room_sim killed mid-run: named within --step-timeout, the graph stopped, no metrics.

One process per node in a two-AP room (``lifi_grid=1``, sss-ttt), real DDS on loopback
(the default backend), a domain of its own. The run goes into the folder of an earlier
run with ``overwrite``, so the replacement of a previous run is checked end to end too.
"""

import json
import signal
import time

from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.orchestrator import EXIT_DEGRADED, RunOptions, run_graph
from hlwnet_ros.graph.run_report import format_table
from hlwnet_ros.graph.simulator_lost import METRIC_KEYS
from hlwnet_ros.scenario import load_scenario

from graph_checks import kill_at_step

SMALL = load_scenario('ji2024', ['lifi_grid=1'])
STEP_TIMEOUT_S = 3.0


def test_a_killed_simulator_is_named_and_nothing_is_made_up(domain, tmp_path):
    out = tmp_path / 'run'
    out.mkdir()
    for name in ('params.yaml', 'summary.json', 'stale_from_the_last_run.txt'):
        (out / name).write_text('old\n')
    state = {}

    def note(proc, key):  # when the first signal went to ``proc``
        original = proc.signal

        def signal_and_note(sig):
            state.setdefault(key, time.monotonic())
            original(sig)
        proc.signal = signal_and_note

    def keep(procs):
        state['procs'] = procs
        note(next(p for p in procs if p.name == 'room_sim'), 'killed_at')
        note(next(p for p in procs if p.name == 'metrics_recorder'), 'stopped_at')

    cfg = RunConfig(policy='sss-ttt', ues=2, duration_s=3.0, seed=4, scenario=SMALL)
    opts = RunOptions(out_dir=str(out), overwrite=True, step_timeout_s=STEP_TIMEOUT_S,
                      on_discovered=kill_at_step(state, 'room_sim', 10, signal.SIGKILL),
                      adjust_processes=keep)
    outcome = run_graph(cfg, opts, log=lambda t: None)
    assert state.get('room_sim'), 'the kill never happened'
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    assert 'room_sim' in outcome.message and 'incomplete' in outcome.message
    assert not (out / 'stale_from_the_last_run.txt').exists()  # the old run was replaced

    summary = json.loads((out / 'summary.json').read_text())
    graph = summary['graph']
    assert 0 < state['stopped_at'] - state['killed_at'] < STEP_TIMEOUT_S  # noticed, stopped
    assert graph['complete'] is False and graph['nodes_lost'] == ['room_sim']
    assert 'room_sim exited with code -9' in graph['missing'][0]
    assert all(summary[key] is None for key in METRIC_KEYS)
    assert graph['nodes']['room_sim']['exit_code'] == -signal.SIGKILL
    assert all(n['stopped_by'] for name, n in graph['nodes'].items() if name != 'room_sim')
    with BagReader(out) as bag:  # the recorder was stopped cleanly: its bag is finalised
        assert summary['messages'] == bag.message_count > 0
    assert 'no metrics: room_sim exited' in format_table(outcome)


def test_the_incomplete_summary_nulls_every_metric_of_simulate():
    from hlwnet_ros.engine.trials import simulate
    cfg = RunConfig(policy='sss', interval_s=0.1, ues=1, duration_s=0.05, trials=1)
    assert set(METRIC_KEYS) == set(simulate(cfg, workers=1)) - {'config', 'trials'}
