"""``hlwnet doctor``: show the middleware configuration and check that two processes talk.

Prints the backend (and why), ``ROS_DOMAIN_ID``, the discovery configuration
(``CYCLONEDDS_URI`` as it will be used) and the participant limit, then starts
``python -m hlwnet_ros.middleware.echo_node`` as a second process, sends it pings on
per-run topics and waits for the echoes. Exit 0 when the round trip works, 1 when it does
not (with what to look at).
"""

import os
import secrets
import subprocess
import sys
import time

EXIT_OK = 0
EXIT_FAILED = 1
ECHO_MODULE = 'hlwnet_ros.middleware.echo_node'
PINGS = 20
"""Pings timed after the first echo (round-trip statistics)."""


def add_parser(subparsers):
    """Register ``doctor``."""
    p = subparsers.add_parser(
        'doctor', help='check the middleware: backend, domain, discovery, round trip',
        description='Print the middleware backend and why it was chosen, ROS_DOMAIN_ID, the '
                    'DDS discovery configuration in use and the participant limit, then '
                    'start a second process and check that messages make the round trip. '
                    'Exit 0 when they do, 1 when they do not.')
    p.add_argument('--timeout', type=float, default=20.0, metavar='S',
                   help='seconds to wait for the first echo (default 20)')
    p.add_argument('--no-echo', action='store_true',
                   help='only print the configuration; do not start a second process')
    p.set_defaults(func=run)


def run(args) -> int:
    """Print the configuration, then (unless ``--no-echo``) run the round-trip check."""
    from hlwnet_ros.errors import ConfigError
    from hlwnet_ros.middleware import backend, discovery_config
    if not args.timeout > 0:
        raise ConfigError(f'--timeout must be > 0 seconds; got {args.timeout}')
    name, reason = backend.select()
    domain = discovery_config.domain_id()
    print(f'middleware backend : {name} ({reason})')
    print(f'ROS_DOMAIN_ID      : {domain}'
          + ('' if os.environ.get('ROS_DOMAIN_ID') else ' (unset, default)'))
    from hlwnet_ros.middleware import ros_env
    ident = ros_env.middleware_identity(name)
    print(f'rmw implementation : {ident["rmw"]}')
    print(f'ROS distro         : {ident["ros_distro"]}')
    for note in ros_env.other_ros_installs():
        print(f'note               : {note}')
    if name == 'cyclonedds':
        _print_discovery(discovery_config)
    else:
        print(f'discovery          : {ros_env.describe()}')
    if args.no_echo:
        return EXIT_OK
    return _round_trip(args.timeout)


def _print_discovery(discovery_config):
    mode, xml = discovery_config.describe()
    where = {'user': 'CYCLONEDDS_URI set by the user',
             'peers': 'explicit peers from ROS_STATIC_PEERS or HLWNET_DDS_PEERS',
             'loopback': 'loopback only (127.0.0.1, no multicast; the default)',
             'subnet': 'multicast on the default interface (ROS_AUTOMATIC_DISCOVERY_RANGE)'}[mode]
    limit = discovery_config.participant_limit(xml)
    print(f'discovery          : {where}')
    print(f'participant limit  : {limit if limit is not None else "not set (Cyclone default 99)"}'
          ' per host and domain')
    print('discovery XML      :')
    print(_indent(xml))


def _indent(xml):
    """Readable XML (or the text as it is when it is a file URI or not XML)."""
    from xml.dom import minidom
    from xml.parsers.expat import ExpatError
    try:
        pretty = minidom.parseString(xml).toprettyxml(indent='  ')
    except ExpatError:
        return '  ' + xml
    lines = [line for line in pretty.splitlines()[1:] if line.strip()]
    return '\n'.join('  ' + line for line in lines)


def _round_trip(timeout):
    import hlwnet_ros.middleware as mw
    token = secrets.token_hex(4)
    ping_topic, pong_topic = f'/hlwnet_doctor/ping_{token}', f'/hlwnet_doctor/pong_{token}'
    child = subprocess.Popen(
        [sys.executable, '-m', ECHO_MODULE, '--ros-args', '-p', f'ping_topic:={ping_topic}',
         '-p', f'pong_topic:={pong_topic}', '-p', f'lifetime_s:={timeout + 30.0}'],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        node = mw.Node(f'hlwnet_doctor_{token}', argv=[])
        ok, detail = _ping(node, mw, ping_topic, pong_topic, timeout, child)
    finally:
        mw.shutdown()
        _stop(child)
    print(f'round trip         : {"OK" if ok else "FAILED"} - {detail}')
    if not ok:
        err = (child.stderr.read() if child.stderr else '').strip()
        if err:
            print('echo process said  :\n  ' + '\n  '.join(err.splitlines()[-10:]))
        print('check              : same ROS_DOMAIN_ID and discovery settings in both '
              'processes; a firewall on 127.0.0.1; the participant limit', file=sys.stderr)
    return EXIT_OK if ok else EXIT_FAILED


def _ping(node, mw, ping_topic, pong_topic, timeout, child):
    from hlwnet_ros.middleware.clock import wall_msg
    ping_type = mw.get_message_type('hlwnet_msgs/msg/Ping')
    echoes = []
    pub = node.create_publisher(ping_type, ping_topic, mw.RELIABLE_KEEP_ALL)
    node.create_subscription(ping_type, pong_topic,
                             lambda m: echoes.append((m.echo_of, time.perf_counter())),
                             mw.RELIABLE_KEEP_ALL)
    start = time.perf_counter()
    sent = {}

    def send():
        msg = ping_type(origin=node.get_name(), sent=wall_msg(node))
        pub.publish(msg)
        sent[msg.seq] = time.perf_counter()

    while not echoes:
        if child.poll() is not None:
            return False, f'the echo process exited with code {child.returncode}'
        if time.perf_counter() - start > timeout:
            return False, f'no echo within {timeout:g} s (discovery or delivery failed)'
        send()
        node.wait_for(lambda: bool(echoes), 0.2)
    first = echoes[0][1] - start
    echoes.clear()
    rtts = []
    for _ in range(PINGS):
        send()
        if not node.wait_for(lambda: bool(echoes), 2.0):
            return False, 'echoes stopped after the first one'
        seq, t_back = echoes.pop()
        rtts.append((t_back - sent[seq]) * 1e6)
    rtts.sort()
    return True, (f'first echo after {first:.2f} s; round trip median {rtts[len(rtts) // 2]:.0f}'
                  f' us, max {rtts[-1]:.0f} us over {PINGS} pings')


def _stop(child):
    if child.poll() is None:
        child.terminate()
        try:
            child.wait(5)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
