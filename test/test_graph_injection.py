"""Nothing forged gets in: forged, replayed and flooding samples, two graphs, a foreign writer.

A three-UE, two-AP lockstep graph (``lifi_grid=1``, sss-ttt) over real DDS on loopback.
What the user gets is checked: the run's throughput, handovers and LB executions are the
engine's for the same seed (which a clean graph run equals, test_graph_equality), with no
lost message and no node lost, while every injected sample is dropped and counted.
"""

import json
import os
import re
import subprocess
import sys
import time

from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.graph.orchestrator import EXIT_DEGRADED, RunOptions, run_graph
from hlwnet_ros.middleware import backend_name
from hlwnet_ros.middleware.qos import RELIABLE
from hlwnet_ros.nodes import topics as T
from hlwnet_ros.nodes.conversions import SEQ_OFFSET, STEP_OFFSET
from hlwnet_ros.scenario import load_scenario

from graph_injector import NODE, Injector, _with_u64

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""

SMALL = load_scenario('ji2024', ['lifi_grid=1'])
RSS_GROWTH_MB = 20.0
#: What room_sim reads of the injected topics (the recorder reads all of them).
SIM_READS = (T.STEP_DONE, T.FEEDBACK, T.ap_state(0))


def _cfg(duration_s=1.5):
    return RunConfig(policy='sss-ttt', ues=3, speed_mps=3.0, duration_s=duration_s, seed=5,
                     scenario=SMALL)


def test_forged_replayed_and_flooding_samples_change_nothing(domain, tmp_path):
    """Every injected sample is dropped and counted; the metrics are the clean run's."""
    state = {}
    cfg = _cfg(duration_s=4.0)  # the nodes' RSS is read a second after the flood
    opts = RunOptions(out_dir=str(tmp_path), step_timeout_s=10.0, markers=False,
                      allow_writers=(NODE,), on_discovered=Injector(state, at_step=40),
                      adjust_processes=lambda procs: state.update(procs=procs))
    outcome = run_graph(cfg, opts, log=lambda text: None)
    assert state.get('done'), 'the injection never happened'
    assert outcome.exit_code == 0, outcome.message
    summary = outcome.summary
    assert differences(summary, engine_summary(cfg)) == []
    graph = summary['graph']
    assert summary['lost_messages'] == 0 and not graph['nodes_lost'] and graph['complete']
    sent = state['sent']
    assert sent[T.channel_state(0)] >= 10_000
    dropped = summary['dropped']
    recorder, sim = dropped[T.RECORDER_NODE], dropped[T.SIM_NODE]
    # the recorder reads every injected topic, room_sim three of them: all of it dropped
    assert recorder['total'] == sum(sent.values()), (recorder, sent)
    assert sim['total'] == sum(sent[t] for t in SIM_READS), (sim, sent)
    assert recorder['by_reason']['run_id'] > 0 and recorder['by_reason']['seq'] > 0
    assert recorder['by_reason']['malformed'] >= 4  # the run's id, but malformed
    from hlwnet_ros.cli.main import main
    assert main(['replay', str(tmp_path), '--check']) == 0  # the bag holds what was accepted
    # room_sim knows the step it is in: a replay of an old step is dropped for its step
    assert sim['by_reason']['run_id'] > 0 and sim['by_reason']['step'] > 0
    assert 'rss_after' in state, 'the run ended before the RSS after the flood was read'
    for name, before in state['rss_before'].items():
        after = state['rss_after'][name]
        assert after - before < RSS_GROWTH_MB, f'{name}: {before:.1f} -> {after:.1f} MB'
    print(f'flood of {sum(sent.values())} samples in {state["flood_s"]:.2f} s; RSS growth MB',
          {n: round(state['rss_after'][n] - b, 1) for n, b in state['rss_before'].items()},
          'dropped', {n: d['by_reason'] for n, d in dropped.items()})


def _hlwnet(*args, env=None):
    return subprocess.Popen([sys.executable, '-m', 'hlwnet_ros', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)


def test_a_second_graph_on_a_busy_domain_is_refused(domain, tmp_path, capsys):
    """`hlwnet run` onto a live graph's domain exits 2 naming it; the first is unharmed."""
    from hlwnet_ros.cli.main import main
    first_out, second_out = tmp_path / 'first', tmp_path / 'second'
    # 15 s: the first graph must still run while the second looks (at 3 s its 300 steps took
    # about a second on rclpy, and the second graph's check came after it had ended)
    cfg = _cfg(duration_s=15.0)
    args = ['--policy', 'sss-ttt', '--ues', '3', '--speed', '3', '--duration', '15',
            '--seed', '5', '--set', 'lifi_grid=1', '--no-markers', '--step-timeout', '10']
    first = _hlwnet('run', *args, '--out', str(first_out), env=dict(os.environ))
    try:
        deadline = time.monotonic() + 120
        line = ''
        while 'graph discovered' not in line and time.monotonic() < deadline:
            line = first.stdout.readline()
            assert line or first.poll() is None, 'the first graph ended before it ran'
        rc = main(['run', *args, '--out', str(second_out)])
        err = capsys.readouterr().err
        out, _ = first.communicate(timeout=180)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert rc == 2, err
    assert f'domain {os.environ["ROS_DOMAIN_ID"]}' in err, err
    assert re.search(r'nodes /(room_sim|metrics_recorder|ap_\d+|ue_\d+)', err), err
    assert not second_out.exists()  # refused before anything was written
    assert first.returncode == 0, out[-3000:]
    import json
    summary = json.loads((first_out / 'summary.json').read_text())
    assert differences(summary, engine_summary(cfg)) == []
    assert summary['lost_messages'] == 0 and not summary['graph']['nodes_lost']


WRITER = '''
import sys, time
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile
from hlwnet_msgs.msg import StepDone, Topology
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node('plain_rclpy_writer')
# what a user's node does to publish into a graph: the run id from the latched topology
latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
topology = []
node.create_subscription(Topology, '/hlwnet/topology', topology.append, latched)
done = node.create_publisher(StepDone, '/hlwnet/step_done', 10)
deadline = time.monotonic() + 150
while not topology and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
while time.monotonic() < deadline:  # a recorder-role report: harmless, but not the run's
    done.publish(StepDone(run_id=topology[0].run_id, role=StepDone.ROLE_RECORDER))
    rclpy.spin_once(node, timeout_sec=0.1)
'''


def test_a_foreign_writer_stops_the_run(domain, tmp_path):
    """A plain rclpy node that reads the run id and publishes, undeclared: rc 3 naming it."""
    from hlwnet_ros.middleware import ros_env
    writer = subprocess.Popen([sys.executable, '-c', WRITER, os.environ['ROS_DOMAIN_ID']],
                              stderr=subprocess.PIPE, text=True,
                              env=dict(ros_env.process_environment(),
                                       HLWNET_MIDDLEWARE='rclpy'))
    try:
        outcome = run_graph(_cfg(duration_s=20.0),
                            RunOptions(out_dir=str(tmp_path), step_timeout_s=10.0,
                                       markers=False), log=lambda text: None)
    finally:
        writer.kill()
        writer.wait()
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    message = outcome.message
    assert "'plain_rclpy_writer'" in message and T.STEP_DONE in message, message
    assert 'GID' in message and 'GID ?' not in message, message


class Impostor:
    """An ``on_discovered`` hook: a node named ``ue_0`` (in the orchestrator's process).

    Made once step ``at_step`` is served; as soon as room_sim and the recorder read its
    writers (before the writer watch has seen them twice, on Cyclone DDS) it sends ue_0's
    last real UeFeedback and StepDone again, from its own writers, with the run's id, the
    next step and a ``seq`` far above the true sender's: accepted, each would set ue_0's
    ``seq`` base out of the true agent's reach.
    """

    def __init__(self, state, at_step=3):
        self.state, self.at_step = state, at_step
        self.captured = {}
        self.pubs = None

    def __call__(self, probe):
        import hlwnet_ros.middleware as mw
        self.mw = mw
        self.cls = {t: mw.get_message_type(T.TYPES[t]) for t in (T.FEEDBACK, T.STEP_DONE)}
        for topic, c in self.cls.items():
            probe.create_subscription(c, topic, self._capture(topic), RELIABLE(10), raw=True)
        probe.create_subscription(mw.get_message_type(T.TYPES[T.THROUGHPUT]), T.THROUGHPUT,
                                  self._on_step, T.RECORDER_QOS)
        self.state['sent'] = 0

    def _capture(self, topic):
        def keep(data):  # ue_0's own: UeFeedback.ue_id (36) or StepDone role UE (36), id (40)
            data = bytes(data)
            mine = data[36:40] == bytes(4) if topic == T.FEEDBACK else \
                data[36] == 1 and data[40:44] == bytes(4)
            if mine:
                self.captured[topic] = data
        return keep

    def _on_step(self, msg):
        if msg.step < self.at_step or self.state['sent'] or len(self.captured) < len(self.cls):
            return
        if self.pubs is None:
            self.node = self.mw.Node(T.ue_node(0), argv=[])
            self.pubs = {t: self.node.create_publisher(c, t, T.QOS[t])
                         for t, c in self.cls.items()}
        if any(p.get_subscription_count() < 2 for p in self.pubs.values()):
            return
        for topic, data in self.captured.items():
            data = _with_u64(data, SEQ_OFFSET, 2 ** 40)
            self.pubs[topic].publish_raw(_with_u64(data, STEP_OFFSET, int(msg.step) + 1))
            self.state['sent'] += 1


def test_an_impostor_under_a_graph_node_name_is_dropped_and_stops_the_run(domain, tmp_path):
    """A node named ue_0 in another participant: its samples never count; rc 3 naming it.

    What the user is told names ue_0 and both participants (which one is the run's own
    cannot be told on rclpy).

    On Cyclone DDS the nodes drop them (reason ``writer``: not a writer the true ue_0
    announced), so ue_0's ``seq`` base stays its own and no sample of ue_0 is refused for
    its order; on both backends the writer watch stops the run (ue_0 writing from a
    second participant).
    """
    state = {}
    cfg = _cfg(duration_s=20.0)
    opts = RunOptions(out_dir=str(tmp_path), step_timeout_s=10.0, markers=False,
                      on_discovered=Impostor(state))
    started = time.monotonic()
    outcome = run_graph(cfg, opts, log=lambda text: None)
    cyclone = backend_name() == 'cyclonedds'
    # on rclpy the watch may stop the run before Fast DDS has matched the impostor's writers
    assert state.get('sent') == 2 or not cyclone, ('the impostor never sent', outcome.message)
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    message = outcome.message
    assert 'ue_0 (participants ' in message and 'another hlwnet graph' in message, message
    assert time.monotonic() - started < 60
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['graph']['complete'] is False and summary['throughput_mbps'] is None
    assert 'ue_0 (participants ' in summary['graph']['missing'][0]
    if not cyclone:  # rclpy: the watch alone (no writer GUID per sample)
        return
    with BagReader(tmp_path) as bag:  # what the recorder accepted: ue_0's own samples only
        seqs = [m.seq for _, _, m in bag.messages([T.FEEDBACK, T.STEP_DONE])]
    assert seqs and max(seqs) < 2 ** 40
    for node in (T.SIM_NODE, T.RECORDER_NODE):  # both read feedback and step_done
        log = (tmp_path / 'logs' / f'{node}.log').read_text()
        assert '(writer): a sample of ue_0' in log and '(seq)' not in log, log[-2000:]


EARLY_TWIN = '''
import sys, time
import hlwnet_ros.middleware as mw
from hlwnet_ros.nodes import topics as T
node = mw.Node('ue_0', argv=[])
node.create_publisher(mw.get_message_type(T.TYPES[T.STEP_DONE]), T.STEP_DONE,
                      T.QOS[T.STEP_DONE])
deadline = time.monotonic() + float(sys.argv[1])
while time.monotonic() < deadline:
    mw.spin_once(node, timeout_sec=0.1)
'''


def test_a_twin_gone_before_the_graph_is_up_still_stops_the_run(domain, tmp_path):
    """A second ``ue_0`` that lives only while this graph comes up: rc 3 naming it.

    What happened in CI with two graphs started at once: one was stopped by its watch
    before the other was discovered, and the other ran on with both agents lost at step 0,
    saying nothing of the first graph. The watch now runs from the start.
    """
    from hlwnet_ros.middleware import ros_env
    twins = []

    def start_twin_and_delay_ue1(procs):
        # after the domain guard (it would refuse the run), before the nodes start
        twins.append(subprocess.Popen(
            [sys.executable, '-c', EARLY_TWIN, '6'], stderr=subprocess.PIPE, text=True,
            env=dict(ros_env.process_environment(), HLWNET_MIDDLEWARE=backend_name())))
        ue = next(p for p in procs if p.name == 'ue_1')
        ue.command = ['sh', '-c', 'sleep 12; exec "$0" "$@"', *ue.command]
    try:
        outcome = run_graph(_cfg(duration_s=2.0),
                            RunOptions(out_dir=str(tmp_path), step_timeout_s=10.0,
                                       markers=False, adjust_processes=start_twin_and_delay_ue1),
                            log=lambda text: None)
        twin_err = twins[0].communicate(timeout=60)[1]
    finally:
        for twin in twins:
            if twin.poll() is None:
                twin.kill()
                twin.wait()
    assert twins[0].returncode == 0, twin_err[-2000:]
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    assert 'another hlwnet graph on this domain' in outcome.message, outcome.message
    assert 'ue_0 (participants ' in outcome.message, outcome.message
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['graph']['complete'] is False and summary['throughput_mbps'] is None


def test_two_graphs_started_at_the_same_moment_do_not_corrupt_each_other(domain, tmp_path):
    """Both past the domain guard: each stops (rc 3) naming the nodes the other runs too.

    At least one is stopped (or, should one start enough earlier, refused by the guard:
    rc 2); one that ends rc 0 (the other stopped before it sent anything into it) has the
    engine's metrics. Never both rc 0.
    """
    args = ['--policy', 'sss-ttt', '--ues', '2', '--speed', '3', '--duration', '5',
            '--seed', '5', '--set', 'lifi_grid=1', '--no-markers', '--step-timeout', '10']
    runs = [_hlwnet('run', *args, '--out', str(tmp_path / name), env=dict(os.environ))
            for name in ('a', 'b')]
    try:
        outs = [run.communicate(timeout=240)[0] for run in runs]
    finally:
        for run in runs:
            if run.poll() is None:
                run.kill()
                run.wait()
    codes = [run.returncode for run in runs]
    assert set(codes) <= {0, 2, 3} and codes != [0, 0], (codes, [o[-1500:] for o in outs])
    for name, code, out in zip('ab', codes, outs):
        if code == 3:  # stopped naming the doubled nodes, and no metrics of a mixed input
            assert 'another hlwnet graph on this domain' in out, out[-2000:]
            assert re.search(r'(ue|ap)_\d+ \(participants [0-9a-f]+ and [0-9a-f]+\)', out)
            summary = json.loads((tmp_path / name / 'summary.json').read_text())
            assert summary['graph']['complete'] is False and summary['throughput_mbps'] is None
        elif code == 2:
            assert 'another hlwnet graph is live' in out, out[-2000:]
        else:  # the other stopped or was refused: this one's metrics are the engine's
            summary = json.loads((tmp_path / name / 'summary.json').read_text())
            cfg = RunConfig(policy='sss-ttt', ues=2, speed_mps=3.0, duration_s=5.0, seed=5,
                            scenario=SMALL)
            assert differences(summary, engine_summary(cfg)) == []
