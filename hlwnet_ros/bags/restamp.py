"""Replay onto a live graph: its run id, read from ``/hlwnet/topology``, on what is sent.

A graph drops every sample whose ``run_id`` is not its own
(:mod:`hlwnet_ros.nodes.sender_checks`), and a bag holds the run id of the run it
recorded. :func:`live_run_id` reads the id of the graph live on the domain from its
latched topology; :func:`restampers` rewrites the 8 bytes of ``run_id`` in each recorded
message (its offset is fixed per type: ``seq``, then ``run_id``), so the CDR is otherwise
the bag's own.
"""

import time

from hlwnet_ros.bags.cdr_peek import static_offsets

TOPOLOGY = '/hlwnet/topology'
TOPOLOGY_TYPE = 'hlwnet_msgs/msg/Topology'


def live_run_id(node, wait_s: float):
    """The run id of the graph whose topology ``node`` receives within ``wait_s`` (or None)."""
    import hlwnet_ros.middleware as mw
    from hlwnet_ros.middleware.qos import TRANSIENT_LOCAL_TOPOLOGY
    from hlwnet_ros.nodes.conversions import raw_run_id
    got = []
    node.create_subscription(TOPOLOGY_TYPE, TOPOLOGY, got.append, TRANSIENT_LOCAL_TOPOLOGY,
                             raw=True)
    deadline = time.monotonic() + wait_s
    while not got and time.monotonic() < deadline:
        mw.spin_once(node, timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))
    return raw_run_id(got[0]) if got else None


def restampers(registry, topic_types: dict, run_id: int) -> dict:
    """``{topic: data -> data}`` putting ``run_id`` into messages of types that carry one."""
    new = int(run_id).to_bytes(8, 'little')
    out = {}
    for topic, type_name in topic_types.items():
        try:
            spot = static_offsets(registry, type_name).get('run_id')
        except Exception:  # noqa: BLE001 - a type without a static layout has no run id
            spot = None
        if spot is None or spot[1] != 'Q':
            continue
        offset = spot[0]

        def restamp(data, offset=offset):
            data = bytes(data)
            return data[:offset] + new + data[offset + 8:]
        out[topic] = restamp
    return out
