"""The writer watch's rules, on the graph data a probe returns.

The graph API itself is tested live in test_graph_injection.py (a foreign writer stops a
run there); here a stand-in returns chosen writer lists, so each rule is checked exactly.
"""

from hlwnet_ros.graph import writer_watch
from hlwnet_ros.graph.writer_watch import NAMELESS_GRACE_S, WATCH_EVERY_S, WriterWatch
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.common import UNKNOWN_NODE


class Graph:
    """What ``get_publishers_info_by_topic`` returns: topic -> list of writer infos."""

    def __init__(self):
        self.writers = {}

    def get_publishers_info_by_topic(self, topic):
        """The writers of ``topic``."""
        return self.writers.get(topic, [])


def _writer(node, gid_byte, ns='/'):
    return {'node_name': node, 'node_namespace': ns, 'endpoint_gid': [gid_byte] * 16}


def _looks(watch, clock, n):
    out = []
    for _ in range(n):
        clock[0] += WATCH_EVERY_S
        out.append(watch.poll())
    return out


def test_a_named_foreign_writer_is_reported_on_its_second_look(monkeypatch):
    """Seen twice in a row: reported; the graph's own writers never are."""
    clock = [100.0]
    monkeypatch.setattr(writer_watch.time, 'monotonic', lambda: clock[0])
    graph = Graph()
    graph.writers[topics.FEEDBACK] = [_writer('ue_0', 1), _writer('forger', 9)]
    watch = WriterWatch(graph, n_ues=2, n_aps=17)
    first, second = _looks(watch, clock, 2)
    assert first == [] and [key[1] for key in second] == ['forger']


def test_a_nameless_writer_counts_only_after_the_grace(monkeypatch):
    """A participant's writers are nameless until its discovery info names their node."""
    clock = [100.0]
    monkeypatch.setattr(writer_watch.time, 'monotonic', lambda: clock[0])
    graph = Graph()
    graph.writers[topics.STEP_DONE] = [_writer(UNKNOWN_NODE, 4)]
    watch = WriterWatch(graph, n_ues=2, n_aps=17)
    early = _looks(watch, clock, int(NAMELESS_GRACE_S / WATCH_EVERY_S) - 1)
    assert all(found == [] for found in early)
    graph.writers[topics.STEP_DONE] = [_writer('ue_1', 4)]  # named now: ours
    assert _looks(watch, clock, 3) == [[], [], []]
    graph.writers[topics.STEP_DONE] = [_writer(UNKNOWN_NODE, 5)]  # stays nameless
    found = _looks(watch, clock, int(NAMELESS_GRACE_S / WATCH_EVERY_S) + 1)
    assert found[-1] and found[-1][0][1] == UNKNOWN_NODE


def test_a_graph_name_written_from_two_participants_is_reported(monkeypatch):
    """An impostor (or a second graph) under room_sim's name: both writers reported."""
    clock = [100.0]
    monkeypatch.setattr(writer_watch.time, 'monotonic', lambda: clock[0])
    graph = Graph()
    graph.writers[topics.channel_state(0)] = [_writer('room_sim', 1)]
    watch = WriterWatch(graph, n_ues=1, n_aps=17)
    assert _looks(watch, clock, 2) == [[], []]
    graph.writers[topics.channel_state(0)] = [_writer('room_sim', 1), _writer('room_sim', 2)]
    found = _looks(watch, clock, 2)
    assert found[0] == [] and len(found[1]) == 2 and 'room_sim' in watch.twice
