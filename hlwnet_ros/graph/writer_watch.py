"""Foreign writers: a writer of a graph topic that belongs to no node of the run.

rclpy 7.1.5 gives a subscription callback no publisher GID, so a node cannot tell a forged
sample with the right run id from its true sender's. The orchestrator therefore watches
the writers of every topic the nodes read (``get_publishers_info_by_topic``, once a
second while the run goes on): a writer whose node is not one of the run's nodes (the
graph's names in the root namespace, plus ``hlwnet run --allow-writer NODE``) seen twice
in a row stops the run with exit code 3, naming its node, namespace, topic and GID. So
does a writer under a graph node's name from another participant than the one that name
was first seen on (an impostor named ``ue_0``: the GUID prefix, the first 12 bytes of the
GID, is the participant's). The same watch runs on the Cyclone backend (whose endpoints
carry their GID too), where the nodes also drop such samples themselves
(:mod:`hlwnet_ros.nodes.sender_checks`, reason ``writer``).
"""

import time

from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.common import UNKNOWN_NODE, graph_node_names

WATCH_EVERY_S = 1.0
"""Seconds between two looks at the writers (a foreign one must be seen twice)."""
NAMELESS_GRACE_S = 10.0
"""Seconds a writer with no node name must stay so before it counts as foreign: a
participant's writers are discovered before its ``ros_discovery_info`` names their node,
and a composed graph's container (70 nodes) stayed nameless for two looks in a row on a
loaded host, which stopped a clean realtime run."""
OWN_EXTRA = (topics.VISUALIZER_NODE,)


def watched_topics(n_ues: int, n_aps: int) -> list:
    """The topics graph nodes read (a writer there can steer the run)."""
    out = [topics.CLOCK, topics.TOPOLOGY, topics.SNAPSHOT, topics.THROUGHPUT, topics.FEEDBACK,
           topics.ASSIGNMENT, topics.HANDOVER_EVENTS, topics.STEP_DONE, topics.UES_DONE]
    out += [topics.channel_state(k) for k in range(n_ues)]
    return out + [topics.ap_state(a) for a in range(n_aps)]


def _field(info, name):
    return info[name] if isinstance(info, dict) else getattr(info, name, None)


def format_gid(gid) -> str:
    """A GID as hex (rclpy gives a list of ints, Cyclone 16 bytes)."""
    if gid is None:
        return '?'
    return bytes(int(b) & 0xFF for b in gid).hex()


class WriterWatch:
    """Finds the run's foreign writers (see the module docstring).

    Args:
        probe: the orchestrator's node.
        n_ues: UEs of the run.
        n_aps: APs of the run.
        allowed: node names declared as writers (``--allow-writer``).
    """

    def __init__(self, probe, n_ues: int, n_aps: int, allowed=()):
        self.probe = probe
        self.topics = watched_topics(n_ues, n_aps)
        self.own = graph_node_names(n_ues, n_aps) | set(OWN_EXTRA) | set(allowed)
        self._seen = {}
        """Foreign writer -> when it was first seen (on consecutive looks)."""
        self._next = 0.0
        self._participants = {}
        """Own node name -> the GID prefixes (participants) it was seen writing from."""
        self.twice = {}
        """Own node name -> its GID prefixes, for a name written from two participants."""

    def poll(self, doubled_only: bool = False) -> list:
        """Foreign writers seen on this look and the one before (at most once a second).

        A graph node's name written from a second participant flags the writers of both:
        which is this run's cannot be told on rclpy (no participant GID of its own nodes),
        and either way the run's input is no longer its own (another graph started on the
        domain at the same moment, both past the domain guard; or an impostor).

        Args:
            doubled_only: return only those (while the graph is discovered: a slow
                discovery leaves writers nameless for long, and a user's node may join
                before ``--allow-writer`` matters).
        """
        now = time.monotonic()
        if now < self._next:
            return []
        self._next = now + WATCH_EVERY_S
        found, own = {}, {}
        for topic in self.topics:
            for info in self.probe.get_publishers_info_by_topic(topic):
                name, ns = _field(info, 'node_name'), _field(info, 'node_namespace') or '/'
                gid = format_gid(_field(info, 'endpoint_gid'))
                if name in self.own and ns == '/':
                    self._participants.setdefault(name, set()).add(gid[:24])
                    own.setdefault(name, []).append((topic, name, ns, gid))
                    continue
                found[(topic, name, ns, gid)] = None
        for name, writers in own.items():
            prefixes = self._participants[name]
            if len(prefixes) > 1:
                self.twice[name] = sorted(prefixes)
                found.update((key, None) for key in writers)
        self._seen = {key: self._seen.get(key, now) for key in found}
        return [key for key, since in self._seen.items() if since < now and (
            key[1] != UNKNOWN_NODE or now - since >= NAMELESS_GRACE_S) and (
            not doubled_only or key[1] in self.twice)]

    def describe(self, foreign) -> str:
        """One line naming every foreign writer."""
        twice = sorted(name for name in self.twice if any(f[1] == name for f in foreign))
        if twice:  # another graph: its names, its participants, and what to do
            shown = ', '.join(f'{n} (participants {" and ".join(self.twice[n])})'
                              for n in twice[:4])
            return (f'another hlwnet graph on this domain (started at the same moment, or an '
                    f'impostor under its node names), run stopped: graph nodes written from '
                    f'two participants: {shown}{" ..." if len(twice) > 4 else ""}; give each '
                    'run its own domain (--domain N, or --domain auto)')
        parts = [f'node {"(no ROS node)" if name == UNKNOWN_NODE else name!r} in namespace '
                 f'{ns!r} writes {topic} (GID {gid})' for topic, name, ns, gid in foreign[:6]]
        more = f' (+{len(foreign) - 6} more)' if len(foreign) > 6 else ''
        return ('foreign writer on the graph, run stopped: ' + '; '.join(parts) + more
                + '; declare a writer of yours with hlwnet run --allow-writer NODE')
