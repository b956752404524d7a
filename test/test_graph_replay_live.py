"""``hlwnet replay`` onto a live graph: restamped with its run id, declared, harmless.

A short recorded run (two UEs, 0.3 s) is replayed by the real CLI, in a process of its own,
onto a live graph of the same room declared with ``allow_writers=('hlwnet_replay',)``,
once that graph is past the recorded run's last step. The replayed samples carry the live
run id (none is dropped as another run's, and on Cyclone DDS none for its writer: the
replay is declared), the writer watch lets the declared replay be, and the recorded
samples, old by ``seq`` and step, are dropped by the order checks as a replay must be: the
live run's metrics stay the engine's.
"""

import os
import subprocess
import sys

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.nodes import topics as T
from hlwnet_ros.scenario import load_scenario

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""

SMALL = load_scenario('ji2024', ['lifi_grid=1'])
#: what the graph's nodes read (not /clock: a replayed clock would only move sim-time timers)
REPLAYED = (T.STEP_DONE, T.FEEDBACK, T.THROUGHPUT, T.channel_state(0), T.ap_state(0))


def _cfg(duration_s):
    return RunConfig(policy='sss-ttt', ues=2, speed_mps=3.0, duration_s=duration_s, seed=6,
                     scenario=SMALL)


def test_a_replay_onto_a_live_graph_is_restamped_and_changes_nothing(domain, tmp_path):
    recorded, live = tmp_path / 'recorded', tmp_path / 'live'
    first = run_graph(_cfg(0.3), RunOptions(out_dir=str(recorded), markers=False),
                      log=lambda text: None)
    assert first.exit_code == 0, first.message
    state = {}

    def replay_when_past(probe):
        import hlwnet_ros.middleware as mw

        def on_step(msg):
            if msg.step >= 60 and 'replay' not in state:  # past the recording's 30 steps
                state['replay'] = subprocess.Popen(
                    [sys.executable, '-m', 'hlwnet_ros', 'replay', str(recorded), '--rate',
                     '10', '--delay', '1', '--topics', *REPLAYED],
                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                    env=dict(os.environ))
        probe.create_subscription(mw.get_message_type(T.TYPES[T.THROUGHPUT]), T.THROUGHPUT,
                                  on_step, T.RECORDER_QOS)

    # long enough for the replay (a new interpreter, discovery, --delay 1, 0.03 s of samples)
    # to end well before: at 10 s the live graph ran its 1000 steps in 2.5 s (Cyclone, 393
    # steps/s) and 4.4 s (rclpy), and a replay that came after the last step reached nothing
    cfg = _cfg(30.0)
    outcome = run_graph(cfg, RunOptions(out_dir=str(live), markers=False, step_timeout_s=10.0,
                                        allow_writers=('hlwnet_replay',),
                                        on_discovered=replay_when_past),
                        log=lambda text: None)
    replay = state.get('replay')
    assert replay is not None, 'the replay never started'
    out, _ = replay.communicate(timeout=60)
    assert replay.returncode == 0, out
    assert outcome.exit_code == 0, outcome.message  # not stopped as a foreign writer
    summary = outcome.summary
    assert "restamped with the live graph's run id" in out, out
    sent = int(out.split('replayed ')[1].split()[0])
    assert sent > 100
    assert differences(summary, engine_summary(cfg)) == []
    assert summary['lost_messages'] == 0 and not summary['graph']['nodes_lost']
    recorder = summary['dropped'][T.RECORDER_NODE]
    reasons = recorder['by_reason']
    # every replayed sample reached the recorder's checks as this run's, and was old there
    assert reasons['run_id'] == 0 and reasons['writer'] == 0 and reasons['malformed'] == 0
    assert recorder['total'] == sent and reasons['seq'] + reasons['step'] == sent, recorder
