"""The domain guard's look at a busy domain: which node names make it a graph, how long.

Real DDS participants (each available backend, this test's own loopback domain): the
probe and the nodes it should or should not count live in this process.
"""

import time

from hlwnet_ros.graph import domain_guard


def test_graph_nodes_are_named_and_other_nodes_are_not(mw):
    """A UE agent and room_sim count as a graph; a user's own listener does not."""
    probe = mw.Node('hlwnet_orchestrator', argv=[])
    graph = [mw.Node('room_sim', argv=[]), mw.Node('ue_3', argv=[])]
    mine = mw.Node('my_listener', argv=[])
    assert domain_guard.graph_nodes_on(probe, wait_s=5.0) == ['/room_sim', '/ue_3']
    for node in graph + [mine, probe]:
        node.destroy_node()


def test_a_domain_with_only_other_nodes_is_looked_at_briefly(mw):
    """Once any node is seen, the look ends after ``wait_s``, not after the blind wait."""
    probe = mw.Node('hlwnet_orchestrator', argv=[])
    mine = mw.Node('my_listener', argv=[])
    started = time.monotonic()
    assert domain_guard.graph_nodes_on(probe, wait_s=0.5, blind_wait_s=30.0) == []
    assert time.monotonic() - started < 10.0  # the blind wait would be 30 s
    mine.destroy_node()
    probe.destroy_node()


def test_a_domain_where_no_node_is_seen_yet_is_looked_at_longer(mw):
    """No node seen: the look goes on up to ``blind_wait_s`` (discovery is only slow)."""
    probe = mw.Node('hlwnet_orchestrator', argv=[])
    started = time.monotonic()
    assert domain_guard.graph_nodes_on(probe, wait_s=0.2, blind_wait_s=1.5) == []
    assert time.monotonic() - started >= 1.5
    probe.destroy_node()
