"""Cyclone DDS discovery configuration: loopback-only unless the user says otherwise.

By default every participant talks to 127.0.0.1 only (no multicast, unicast SPDP to the
local participant ports) with room for :data:`MAX_PARTICIPANTS` participants on one host
and domain: one simulator, 17 APs, up to 100 UE agents, the recorder, the controller and
the orchestrator's probes need about 125 (ROS2_INTEROP.md section 4.2). Two settings found
necessary for 100+ processes are included: SPDP every 5 s and a 300 s initial locator
prune delay, so a lost first SPDP datagram does not separate two participants for good.

Both backends take ROS 2's own discovery vocabulary; here it is mapped onto Cyclone's
configuration. Precedence: a ``CYCLONEDDS_URI`` the user set is left alone; else peers
(``ROS_STATIC_PEERS``, ROS's semicolon-separated list, or the older ``HLWNET_DDS_PEERS``,
comma-separated) give an explicit multi-host configuration, on the interface with address
``HLWNET_DDS_INTERFACE`` if that is set; else ``ROS_AUTOMATIC_DISCOVERY_RANGE``:
``LOCALHOST`` (and unset, the default here) is loopback, ``SUBNET`` / ``SYSTEM_DEFAULT``
let Cyclone discover by multicast on its default interface, ``OFF`` is refused (the graph
cannot run without discovery). :func:`apply` must run before the first participant of the
process is created.
"""

import os

from hlwnet_ros.errors import ConfigError

MAX_PARTICIPANTS = 150
"""``MaxAutoParticipantIndex``: the hard limit of participants per host and domain."""

SPDP_INTERVAL = '5s'
"""Participant announcement period (Cyclone's default is 30 s)."""

INITIAL_LOCATOR_PRUNE_DELAY = '300s'
"""How long an unanswered peer address is kept (Cyclone's default is 30 s)."""

LOOPBACK_MAX_MESSAGE = '65000B'
"""UDP datagram size on loopback (Cyclone's default is 14720 B): a 50-UE snapshot (14 KB)
then goes as one datagram to each reader instead of eleven fragments."""

LOOPBACK_FRAGMENT = '62000B'
"""Fragment size on loopback (Cyclone's default is 1344 B, sized for Ethernet)."""

PEERS_ENV = 'HLWNET_DDS_PEERS'
ROS_PEERS_ENV = 'ROS_STATIC_PEERS'
RANGE_ENV = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
RANGES = ('LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT', 'OFF')
INTERFACE_ENV = 'HLWNET_DDS_INTERFACE'
"""With :data:`PEERS_ENV`: the address of the network interface DDS uses."""
URI_ENV = 'CYCLONEDDS_URI'

# DDSI port mapping: unicast port = PB + DG * domain + d3 + PG * participant index.
PORT_BASE, DOMAIN_GAIN, PARTICIPANT_GAIN, UNICAST_OFFSET = 7400, 250, 2, 11
MAX_PORT = 65535


def participant_limit_for(domain: int) -> int:
    """:data:`MAX_PARTICIPANTS`, lowered where the domain's ports would pass 65535.

    Domain 232 (the highest ROS 2 allows) has room for 62 participant indices only.
    """
    room = (MAX_PORT - PORT_BASE - DOMAIN_GAIN * domain - UNICAST_OFFSET) // PARTICIPANT_GAIN
    return max(1, min(MAX_PARTICIPANTS, room))


def loopback_xml(domain: int = 0) -> str:
    """Cyclone XML for loopback-only discovery on ``domain``.

    Loopback's 64 KiB MTU allows large datagrams (:data:`LOOPBACK_MAX_MESSAGE`), and one
    receive thread serves a process better than several when ~70 processes share 2 cores
    (together about 25 % less CPU per lockstep step for a 20-UE graph).
    """
    sizes = (f'<MaxMessageSize>{LOOPBACK_MAX_MESSAGE}</MaxMessageSize>'
             f'<FragmentSize>{LOOPBACK_FRAGMENT}</FragmentSize>')
    return _xml(['127.0.0.1'], interface='127.0.0.1',
                max_participants=participant_limit_for(domain), general=sizes,
                internal='<MultipleReceiveThreads>false</MultipleReceiveThreads>')


def peers_xml(peers, domain: int = 0, interface=None) -> str:
    """Cyclone XML for explicit unicast discovery of ``peers`` (multi-host, no multicast).

    ``interface``: the address of the one network interface to use (default: Cyclone's
    choice, which prefers a non-loopback interface).
    """
    return _xml(peers, interface=interface, max_participants=participant_limit_for(domain))


def _xml(peers, interface, max_participants, general='', internal=''):
    iface = (f'<Interfaces><NetworkInterface address="{interface}"/></Interfaces>'
             if interface else '')
    peer_list = ''.join(f'<Peer address="{p}"/>' for p in peers)
    return ('<CycloneDDS><Domain id="any">'
            f'<General>{iface}<AllowMulticast>false</AllowMulticast>{general}</General>'
            '<Discovery><ParticipantIndex>auto</ParticipantIndex>'
            f'<MaxAutoParticipantIndex>{max_participants}</MaxAutoParticipantIndex>'
            f'<Peers>{peer_list}</Peers>'
            f'<SPDPInterval>{SPDP_INTERVAL}</SPDPInterval>'
            f'<InitialLocatorPruneDelay>{INITIAL_LOCATOR_PRUNE_DELAY}</InitialLocatorPruneDelay>'
            '</Discovery>'
            + (f'<Internal>{internal}</Internal>' if internal else '')
            + '</Domain></CycloneDDS>')


def subnet_xml(domain: int = 0) -> str:
    """Cyclone XML for ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``: multicast discovery."""
    return ('<CycloneDDS><Domain id="any"><General><AllowMulticast>default</AllowMulticast>'
            '</General><Discovery><ParticipantIndex>auto</ParticipantIndex>'
            f'<MaxAutoParticipantIndex>{participant_limit_for(domain)}'
            '</MaxAutoParticipantIndex></Discovery></Domain></CycloneDDS>')


def parse_peers(text: str, name: str = PEERS_ENV):
    """Hosts of ``HLWNET_DDS_PEERS`` / ``ROS_STATIC_PEERS`` (``'10.0.0.2, 10.0.0.3'``)."""
    peers = [p.strip() for p in text.replace(';', ',').split(',') if p.strip()]
    for peer in peers:
        if any(c in peer for c in '<>"&\' '):
            raise ConfigError(f'{name}: invalid host {peer!r}')
    if not peers:
        raise ConfigError(f'{name} is set but names no host; unset it for loopback')
    return peers


def describe(environ=None):
    """``(mode, xml)`` the process would use: mode ``'user'``, ``'peers'`` or ``'loopback'``."""
    env = os.environ if environ is None else environ
    domain = domain_id(env)
    peers_var = PEERS_ENV if env.get(PEERS_ENV) else ROS_PEERS_ENV
    scope = env.get(RANGE_ENV, '').strip().upper() or 'LOCALHOST'
    if scope not in RANGES:
        raise ConfigError(f'{RANGE_ENV} must be one of {", ".join(RANGES)}; got '
                          f'{env[RANGE_ENV]!r}')
    if env.get(peers_var, '').strip():
        interface = None
        if env.get(INTERFACE_ENV, '').strip():
            found = parse_peers(env[INTERFACE_ENV], INTERFACE_ENV)
            if len(found) != 1:
                raise ConfigError(f'{INTERFACE_ENV} must name one address; got '
                                  f'{env[INTERFACE_ENV]!r}')
            interface = found[0]
        mode, xml = 'peers', peers_xml(parse_peers(env[peers_var], peers_var), domain,
                                       interface)
    elif scope == 'OFF':
        raise ConfigError(f'{RANGE_ENV}=OFF: the graph needs discovery; use LOCALHOST (the '
                          'default) or name peers in ROS_STATIC_PEERS')
    elif scope in ('SUBNET', 'SYSTEM_DEFAULT'):
        mode, xml = 'subnet', subnet_xml(domain)
    else:
        mode, xml = 'loopback', loopback_xml(domain)
    user = env.get(URI_ENV)
    # A URI equal to ours was set by apply() (in this process or a parent): still ours.
    if user and user != xml:
        return 'user', user
    return mode, xml


def apply(environ=None) -> str:
    """Set ``CYCLONEDDS_URI`` for this process unless the user set it; return the mode."""
    env = os.environ if environ is None else environ
    mode, xml = describe(env)
    if mode != 'user':
        env[URI_ENV] = xml
    return mode


def participant_limit(xml: str):
    """``MaxAutoParticipantIndex`` in ``xml``, or ``None`` if it is not set there."""
    tag = '<MaxAutoParticipantIndex>'
    start = xml.find(tag)
    if start < 0:
        return None
    end = xml.find('<', start + len(tag))
    try:
        return int(xml[start + len(tag):end].strip())
    except ValueError:
        return None


def domain_id(environ=None) -> int:
    """``ROS_DOMAIN_ID`` (default 0).

    Raises:
        ConfigError: not an integer in 0..232 (the range ROS 2 supports with Cyclone).
    """
    env = os.environ if environ is None else environ
    text = env.get('ROS_DOMAIN_ID', '').strip()
    if not text:
        return 0
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 232:
        raise ConfigError(f'ROS_DOMAIN_ID must be an integer in [0, 232]; got {text!r}')
    return value
