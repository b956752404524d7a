"""One graph per domain: refuse a run onto a domain where another graph is live.

Two ``hlwnet run`` on one ``ROS_DOMAIN_ID`` would each take the other's nodes for theirs.
The run id keeps their samples apart (:mod:`hlwnet_ros.nodes.sender_checks`), but the
second run is refused before it starts anything: :func:`refuse_if_live` raises
:class:`DomainBusy` (exit code 2) naming the domain and the graph nodes found there.

Finding out costs nothing on a quiet domain: a DDS participant on domain ``d`` binds the
RTPS unicast ports ``7400 + 250 d + 10 + 2 p`` (and ``+ 11``) for its participant index
``p``, so when none of those ports is taken (:func:`domain_in_use`) no participant is
there. Only then is the domain asked for its node names (a short discovery wait).
:func:`free_domain` is ``hlwnet run --domain auto``: the first domain id nobody uses.
"""

import socket
import time

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware.discovery_config import (DOMAIN_GAIN, PARTICIPANT_GAIN,
                                                    PORT_BASE, participant_limit_for)

DISCOVERY_OFFSET = 10
"""RTPS ``d1``: the metatraffic (discovery) unicast port offset; user data is ``+ 1``."""
LOOK_S = 1.5
"""Longest wait for a busy domain's node names once some node of it was seen."""
BLIND_LOOK_S = 10.0
"""Longest wait while no node at all was seen: the ports say a participant is there, so
discovery is only slow (a loaded host: once in a CI run, 1.5 s found none of a live
graph's nodes on rclpy, and the run went on until the writer watch stopped it)."""
SETTLE_S = 0.5
"""Once one is found, how long no new name may come before the list is complete."""
AUTO_DOMAINS = range(0, 102)
"""Domain ids ``--domain auto`` tries: those whose ports stay below the ephemeral range."""
GRAPH_NODE_PREFIXES = ('room_sim', 'metrics_recorder', 'lb_controller', 'visualizer',
                       'ap_', 'ue_', 'hlwnet_')


class DomainBusy(ConfigError):
    """Another graph is live on the domain of this run (``hlwnet run`` exits 2)."""


def _port_taken(port: int) -> bool:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(('', port))
    except OSError:
        return True
    finally:
        sock.close()
    return False


def domain_in_use(domain: int, participants: int = None) -> bool:
    """Whether any DDS participant on this host holds one of ``domain``'s RTPS ports."""
    limit = participants or participant_limit_for(domain)
    base = PORT_BASE + DOMAIN_GAIN * domain + DISCOVERY_OFFSET
    return any(_port_taken(base + PARTICIPANT_GAIN * p + extra)
               for p in range(limit) for extra in (0, 1))


def free_domain(candidates=AUTO_DOMAINS) -> int:
    """The first domain id of ``candidates`` no participant on this host uses."""
    for domain in candidates:
        if not domain_in_use(domain):
            return domain
    raise ConfigError(f'--domain auto: every domain id in [{candidates[0]}, '
                      f'{candidates[-1]}] has DDS participants on this host')


def graph_nodes_on(probe, wait_s: float = LOOK_S, blind_wait_s: float = BLIND_LOOK_S) -> list:
    """Sorted names of the hlwnet graph nodes ``probe`` discovers.

    It looks for ``wait_s``, or up to ``blind_wait_s`` while it has seen no node at all, and
    stops :data:`SETTLE_S` after the last new graph node.
    """
    import hlwnet_ros.middleware as mw
    started = time.monotonic()
    found, new_at, seen_any = set(), None, False
    while True:
        everyone = {(ns.rstrip('/') + '/' + name) for name, ns in
                    probe.get_node_names_and_namespaces()}
        everyone.discard('/' + probe.get_name())
        seen_any = seen_any or bool(everyone)
        names = {n for n in everyone if n.rsplit('/', 1)[-1].startswith(GRAPH_NODE_PREFIXES)}
        if names - found:
            found |= names
            new_at = time.monotonic()
        now = time.monotonic()
        if now - started > (wait_s if seen_any else max(wait_s, blind_wait_s)) or (
                new_at is not None and now - new_at > SETTLE_S):
            return sorted(found)
        mw.spin_once(probe, timeout_sec=0.05)


def refuse_if_live(domain: int, make_probe) -> None:
    """Raise :class:`DomainBusy` when another graph's nodes are on ``domain``.

    Args:
        domain: this run's domain id.
        make_probe: ``() -> node``, called only when the domain is in use (the node is the
            run's probe: it goes on to watch the run).
    """
    if not domain_in_use(domain):
        return
    nodes = graph_nodes_on(make_probe())
    if nodes:
        more = f' (+{len(nodes) - 12} more)' if len(nodes) > 12 else ''
        raise DomainBusy(f'another hlwnet graph is live on ROS domain {domain}: nodes '
                         f'{", ".join(nodes[:12])}{more}; wait for it to end, or pick another '
                         'domain (--domain N, or --domain auto for a free one)')
