"""Middleware benchmarks (rows for ``hlwnet bench``; register as target ``middleware``).

* CDR serialize / deserialize of a 100-UE ``NetworkSnapshot`` (two float64 arrays of
  1,700 values plus four small ones, 31.7 kB) and of one ``ChannelState``, with the
  middleware's generated codecs and, for comparison, cyclonedds' own ``IdlStruct``.
* Publish-to-callback latency and service round trip inside one process (one participant,
  one WaitSet loop), and the ping/echo round trip to a second process.
"""

import os
import subprocess
import sys
import time

import numpy as np

from hlwnet_ros.bench.timing import measure, row

N_UES, N_APS = 100, 17


def _snapshot(reg, n_ues=N_UES, n_aps=N_APS):
    rng = np.random.default_rng(0)
    cls = reg.message_class('hlwnet_msgs/msg/NetworkSnapshot')
    return cls(step=1, n_ues=n_ues, n_aps=n_aps, sinr_db=rng.normal(size=(n_ues, n_aps)),
               capacity_mbps=rng.random(n_ues * n_aps), rates_mbps=rng.random(n_ues),
               association=rng.integers(-1, n_aps, n_ues).astype(np.int32),
               positions_m=rng.random(2 * n_ues), velocities_mps=rng.random(2 * n_ues))


def serde_rows(quick=False):
    """Serialize/deserialize timings: generated codecs vs cyclonedds IdlStruct."""
    from hlwnet_ros.middleware.cyclone_backend.idl_types import IdlTypes
    from hlwnet_ros.middleware.msg_types import registry
    reg = registry()
    reps = 20 if quick else 200
    rows = []
    snap = _snapshot(reg)
    state = reg.message_class('hlwnet_msgs/msg/ChannelState')(
        n_aps=N_APS, sinr_db=np.zeros(N_APS), capacity_mbps=np.ones(N_APS))
    for label, msg, ues in (('snapshot', snap, N_UES), ('channel_state', state, 1)):
        data = msg.serialize()
        idl = IdlTypes(reg).get(msg.__msgtype__)
        idl_msg = idl.deserialize(data)
        size = {'bytes': len(data)}
        rows.append(row(f'cdr_ser_{label}', ues, measure(msg.serialize, repeats=reps), **size))
        rows.append(row(f'cdr_des_{label}', ues,
                        measure(lambda m=msg, d=data: type(m).deserialize(d), repeats=reps),
                        **size))
        idl_reps = max(5, reps // 10) if label == 'snapshot' else reps
        rows.append(row(f'idl_ser_{label}', ues,
                        measure(lambda m=idl_msg: m.serialize(use_version_2=False),
                                repeats=idl_reps), **size))
        rows.append(row(f'idl_des_{label}', ues,
                        measure(lambda d=data: idl.deserialize(d), repeats=idl_reps), **size))
    return rows


def loop_rows(quick=False):
    """In-process publish->callback and service round trip on the Cyclone backend."""
    from hlwnet_ros.middleware import cyclone_backend as mw
    from hlwnet_ros.middleware.qos import RELIABLE
    os.environ.setdefault('ROS_DOMAIN_ID', '231')
    reps = 50 if quick else 500
    node = mw.Node('bench_loop', argv=[])
    try:
        reg = node.context.registry
        snap = _snapshot(reg)
        got = []
        node.create_subscription(type(snap), '/bench/snapshot', got.append, RELIABLE(10))
        pub = node.create_publisher(type(snap), '/bench/snapshot', RELIABLE(10))
        node.wait_for(lambda: pub.get_subscription_count() > 0, 5.0)

        def one_message():
            n = len(got)
            pub.publish(snap)
            while len(got) == n:
                node.context.spin_once(1.0)
            got.clear()
        rows = [row('pubsub_snapshot_in_process', N_UES, measure(one_message, repeats=reps))]
        srv = reg.service_type('hlwnet_msgs/srv/GetUpdateInterval')
        node.create_service(srv, '/bench/interval', lambda req, resp: resp)
        client = node.create_client(srv, '/bench/interval')
        client.wait_for_service(5.0)
        request = srv.Request(ue_id=1)

        def one_call():
            mw.spin_until_future_complete(node, client.call_async(request), 5.0)
        rows.append(row('service_call_in_process', 1, measure(one_call, repeats=reps)))
        return rows
    finally:
        mw.shutdown()


def echo_rows(quick=False):
    """Ping -> echo process -> back: cross-process round trip of a small message."""
    from hlwnet_ros.middleware import cyclone_backend as mw
    from hlwnet_ros.middleware.qos import RELIABLE_KEEP_ALL
    os.environ.setdefault('ROS_DOMAIN_ID', '231')
    child = subprocess.Popen([sys.executable, '-m', 'hlwnet_ros.middleware.echo_node',
                              '--ros-args', '-p', 'ping_topic:=/bench/ping', '-p',
                              'pong_topic:=/bench/pong', '-p', 'lifetime_s:=120'],
                             stderr=subprocess.DEVNULL)
    try:
        node = mw.Node('bench_echo', argv=[])
        ping = node.context.registry.message_class('hlwnet_msgs/msg/Ping')
        back = []
        node.create_subscription(ping, '/bench/pong', back.append, RELIABLE_KEEP_ALL)
        pub = node.create_publisher(ping, '/bench/ping', RELIABLE_KEEP_ALL)
        node.wait_for(lambda: pub.get_subscription_count() > 0 and
                      node.count_publishers('/bench/pong') > 0, 30.0)
        time.sleep(0.2)
        msg = ping(origin='bench')

        def round_trip():
            pub.publish(msg)
            while not back:
                node.context.spin_once(1.0)
            back.clear()
        return [row('ping_echo_two_processes', 1,
                    measure(round_trip, repeats=50 if quick else 500))]
    finally:
        mw.shutdown()
        child.terminate()
        child.wait(10)


def run(quick=False):
    """All middleware benchmark rows."""
    return serde_rows(quick) + loop_rows(quick) + echo_rows(quick)


if __name__ == '__main__':
    for r in run(quick='--quick' in sys.argv):
        print(f'{r["name"]:<32} {r["median_us"]:>10.1f} us (min {r["min_us"]:.1f}, '
              f'max {r["max_us"]:.1f})')
