"""Real runs recorded to a bag: the bag, its counts, the signalling latency, domains.

Real Cyclone DDS on loopback, a domain per test. The recorded run is composed (one
process) to stay cheap; the fault tests are in ``test_graph_faults.py``.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

from hlwnet_ros.cli.main import main as hlwnet
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.signalling_latency import LEGS, SignallingLatency

from graph_checks import bag_problems, open_with_rosbags

ROOT = Path(__file__).resolve().parent.parent


def assert_latency_table(table):
    assert set(table) == set(LEGS)
    for leg, q in table.items():
        assert set(q) == {'p50', 'p90', 'p99'}, leg
        assert all(math.isfinite(v) and v >= 0 for v in q.values()), (leg, q)
        assert q['p50'] <= q['p90'] <= q['p99'], (leg, q)


def test_a_composed_run_records_a_complete_bag(domain, tmp_path, capsys):
    """`hlwnet run --compose`: bag + summary, zero loss, info and replay --check agree."""
    out = tmp_path / 't6'
    code = hlwnet(['run', '--ues', '6', '--policy', 'ms-atcnn', '--duration', '1',
                   '--compose', '--quiet', '--out', str(out)])
    assert code == 0
    assert (out / 'metadata.yaml').is_file() and list(out.glob('*.mcap'))
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['lost_messages'] == 0 and summary['lost_messages_by_topic'] == {}
    by_topic = summary['messages_by_topic']
    assert by_topic[topics.THROUGHPUT] == 100 and by_topic['/ue_5/channel_state'] == 100
    assert by_topic['/ap_16/get_update_interval/_service_event'] >= 4
    assert bag_problems(out, 100, 0.01) == []
    assert summary['messages'] == sum(by_topic.values()) == open_with_rosbags(out)
    assert_latency_table(summary['signalling_latency_ms'])
    assert_latency_table(summary['signalling_latency_sim_ms'])
    assert summary['initial_associations'] == 6  # one per UE, apart from the handovers
    assert summary['signalling_attempts'] >= summary['handovers']['total']
    if summary['signalling_attempts']:
        assert summary['signalling_latency_ms']['end_to_end']['p50'] > 0
    assert summary['signalling_latency_sim_ms']['end_to_end']['p99'] == 0.0  # lockstep
    capsys.readouterr()
    assert hlwnet(['bag', 'info', str(out)]) == 0
    assert 'message counts match' in capsys.readouterr().out
    assert hlwnet(['replay', str(out), '--check']) == 0


class _Stamp:
    def __init__(self, ns):
        self.sec, self.nanosec = divmod(ns, 1_000_000_000)


class _Event:
    def __init__(self, from_ap, *stamps_ns):
        self.from_ap = from_ap
        (self.request_sent, self.ap_received, self.ap_committed, self.response_received,
         self.old_ap_released) = [_Stamp(ns) for ns in stamps_ns]


def test_signalling_legs_from_the_stamps():
    """Each leg is the difference of its two stamps; an old AP that never released: no e2e."""
    lat = SignallingLatency()
    ms = 1_000_000
    lat.add(_Event(3, 10 * ms, 11 * ms, 13 * ms, 16 * ms, 20 * ms))
    lat.add(_Event(4, 10 * ms, 12 * ms, 12 * ms, 15 * ms, 0))
    lat.add(_Event(-1, 10 * ms, 12 * ms, 12 * ms, 15 * ms, 0))  # initial: counted apart
    wall = lat.wall_ms
    assert wall['request'] == [1.0, 2.0] and wall['admit'] == [2.0, 0.0]
    assert wall['response'] == [3.0, 3.0] and wall['release'] == [4.0]
    assert wall['end_to_end'] == [10.0] and lat.initial_associations == 1
    assert_latency_table(lat.summary_ms())
    # no sim stamps on these events: every sim leg reads 0
    assert lat.summary_sim_ms()['end_to_end'] == {'p50': 0.0, 'p90': 0.0, 'p99': 0.0}
    assert SignallingLatency().summary_ms()['admit']['p99'] == 0.0


def test_sim_legs_come_from_the_sim_stamps_and_step_zero_counts():
    """Sim time 0 is a real stamp: the legs happened because their wall stamps are set."""
    ms = 1_000_000
    ev = _Event(3, 10 * ms, 11 * ms, 13 * ms, 16 * ms, 20 * ms)
    (ev.request_sent_sim, ev.ap_received_sim, ev.ap_committed_sim, ev.response_received_sim,
     ev.old_ap_released_sim) = [_Stamp(ns) for ns in (0, 0, 50 * ms, 50 * ms, 50 * ms)]
    lat = SignallingLatency()
    lat.add(ev)
    assert lat.sim_ms['admit'] == [50.0] and lat.sim_ms['request'] == [0.0]
    assert lat.sim_ms['end_to_end'] == [50.0] and lat.sim_ms['release'] == [0.0]


PUBLISHER = r'''
import sys, time
import hlwnet_ros.middleware as mw
from hlwnet_ros.middleware import qos

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""
node = mw.Node('talker_' + sys.argv[1], argv=[], domain_id=int(sys.argv[1]))
t = mw.get_message_type('hlwnet_msgs/msg/StepDone')
pub = node.create_publisher(t, '/hlwnet/step_done', qos.RELIABLE(10))
print('up', flush=True)
end = time.monotonic() + float(sys.argv[2])
while time.monotonic() < end:
    pub.publish(t(step=int(sys.argv[1])))
    mw.spin_once(node, timeout_sec=0.05)
mw.shutdown()
'''


LISTENER = r'''
import json, sys, time
import hlwnet_ros.middleware as mw
from hlwnet_ros.middleware import qos
node = mw.Node('listener', argv=[], domain_id=int(sys.argv[1]))
t = mw.get_message_type('hlwnet_msgs/msg/StepDone')
got = []
node.create_subscription(t, '/hlwnet/step_done', got.append, qos.RELIABLE(10))
heard = node.wait_for(lambda: len(got) >= 5, 10.0)
end = time.monotonic() + 2.0
while time.monotonic() < end:
    mw.spin_once(node, timeout_sec=0.05)
print(json.dumps({'heard': heard, 'steps': sorted({int(m.step) for m in got}),
                  'publishers': node.count_publishers('/hlwnet/step_done')}))
mw.shutdown()
'''


def test_two_domains_never_see_each_other(domain, tmp_path):
    """A talker on domain A and one on domain B: a listener on B hears only B's.

    Each end is its own process, as ROS nodes are (rclpy holds one domain per context).
    """
    other = domain % 100 + 1  # another domain in 1..101
    procs = [subprocess.Popen([sys.executable, '-c', PUBLISHER, str(d), '8'], cwd=ROOT,
                              stdout=subprocess.PIPE, text=True) for d in (other, domain)]
    try:
        assert all(p.stdout.readline().strip() == 'up' for p in procs)
        done = subprocess.run([sys.executable, '-c', LISTENER, str(domain)], cwd=ROOT,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stderr[-2000:]
        report = json.loads(done.stdout.strip().splitlines()[-1])
        assert report['heard'], 'the own domain was not heard'
        assert report['steps'] == [domain] and report['publishers'] == 1
    finally:
        for p in procs:
            p.wait(timeout=20)
