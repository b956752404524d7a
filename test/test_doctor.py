"""``hlwnet doctor``, backend selection and the discovery configuration it reports."""

import argparse
from pathlib import Path

import pytest

from hlwnet_ros.cli import doctor
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import backend, discovery_config as dc
from hlwnet_ros.middleware.testing import isolate


def run_doctor(*argv):
    """Parse ``hlwnet doctor ARGV`` with the module's own parser and run it."""
    parser = argparse.ArgumentParser(prog='hlwnet')
    doctor.add_parser(parser.add_subparsers())
    args = parser.parse_args(['doctor', *argv])
    return args.func(args)


@pytest.fixture
def domain(monkeypatch, request):
    """This test's own domain, Cyclone DDS backend."""
    monkeypatch.setenv(backend.ENV, 'cyclonedds')
    yield isolate(monkeypatch, request.node.name)
    from hlwnet_ros.middleware import cyclone_backend
    cyclone_backend.shutdown()


def test_doctor_reports_configuration_and_round_trip(domain, capsys, monkeypatch, repo_root):
    """Backend and why, domain, discovery XML, limit, and a working round trip: exit 0."""
    monkeypatch.chdir(repo_root)
    assert run_doctor('--timeout', '20') == 0
    out = capsys.readouterr().out
    assert 'middleware backend : cyclonedds (HLWNET_MIDDLEWARE=cyclonedds)' in out
    assert f'ROS_DOMAIN_ID      : {domain}' in out
    assert 'loopback only' in out and 'participant limit  : 150' in out
    assert '<NetworkInterface address="127.0.0.1"/>' in out
    assert '<AllowMulticast>false</AllowMulticast>' in out
    assert 'round trip         : OK' in out


def test_doctor_fails_clearly_when_the_echo_process_dies(domain, capsys, monkeypatch):
    """If the second process cannot run, doctor says so and exits 1."""
    monkeypatch.setattr(doctor, 'ECHO_MODULE', 'hlwnet_ros.no_such_module')
    assert run_doctor('--timeout', '10') == 1
    captured = capsys.readouterr()
    assert 'round trip         : FAILED - the echo process exited with code 1' in captured.out
    assert 'No module named' in captured.out
    assert 'ROS_DOMAIN_ID' in captured.err


def test_doctor_without_echo_and_with_a_user_uri(monkeypatch, capsys):
    """--no-echo only prints; a user's CYCLONEDDS_URI is shown, not replaced."""
    monkeypatch.setenv(backend.ENV, 'cyclonedds')
    monkeypatch.setenv('CYCLONEDDS_URI', 'file:///etc/cyclone.xml')
    monkeypatch.setenv('ROS_DOMAIN_ID', '12')
    assert run_doctor('--no-echo') == 0
    out = capsys.readouterr().out
    assert 'CYCLONEDDS_URI set by the user' in out and 'file:///etc/cyclone.xml' in out
    assert 'not set (Cyclone default 99)' in out


def test_doctor_rejects_a_bad_timeout():
    """A non-positive --timeout is a configuration error."""
    with pytest.raises(ConfigError, match='--timeout'):
        run_doctor('--timeout', '0')


@pytest.mark.parametrize('value, reason', [
    ('', 'auto and rclpy is not importable'), ('auto', 'auto and rclpy is not importable'),
    ('cyclonedds', 'HLWNET_MIDDLEWARE=cyclonedds'), ('CycloneDDS', 'HLWNET_MIDDLEWARE=cyclone'),
])
def test_backend_selection(monkeypatch, value, reason):
    """HLWNET_MIDDLEWARE picks; auto takes rclpy only when it is importable."""
    monkeypatch.setattr(backend, 'rclpy_available', lambda: False)
    name, why = backend.select({backend.ENV: value})
    assert name == 'cyclonedds' and reason in why


def test_backend_selection_errors(monkeypatch):
    """Unknown values and an unavailable rclpy are configuration errors."""
    monkeypatch.setattr(backend, 'rclpy_available', lambda: False)
    with pytest.raises(ConfigError, match='auto, rclpy, cyclonedds'):
        backend.select({backend.ENV: 'zenoh'})
    with pytest.raises(ConfigError, match='rclpy or hlwnet_msgs is not importable'):
        backend.select({backend.ENV: 'rclpy'})
    monkeypatch.setattr(backend, 'rclpy_available', lambda: True)
    monkeypatch.setattr(backend, 'AUTO_PREFERS_RCLPY', True)
    assert backend.select({}) == ('rclpy', 'HLWNET_MIDDLEWARE=auto and rclpy is importable')
    monkeypatch.setattr(backend, 'AUTO_PREFERS_RCLPY', False)
    name, why = backend.select({})
    assert name == 'cyclonedds' and 'HLWNET_MIDDLEWARE=rclpy uses it' in why


def test_discovery_precedence():
    """User URI untouched; HLWNET_DDS_PEERS is explicit multi-host; else loopback."""
    env = {}
    assert dc.apply(env) == 'loopback'
    assert env[dc.URI_ENV] == dc.loopback_xml(0)
    assert dc.apply(env) == 'loopback'  # our own URI is recognised as ours
    env = {dc.PEERS_ENV: '10.0.0.2, hostb'}
    assert dc.apply(env) == 'peers'
    xml = env[dc.URI_ENV]
    assert '<Peer address="10.0.0.2"/><Peer address="hostb"/>' in xml
    assert 'NetworkInterface' not in xml and '<AllowMulticast>false' in xml
    env = {dc.URI_ENV: '<CycloneDDS/>', dc.PEERS_ENV: 'x'}
    assert dc.apply(env) == 'user' and env[dc.URI_ENV] == '<CycloneDDS/>'
    with pytest.raises(ConfigError, match='names no host'):
        dc.apply({dc.PEERS_ENV: ' , '})
    env = {dc.PEERS_ENV: '10.123.0.1,10.123.0.2', dc.INTERFACE_ENV: '10.123.0.2'}
    assert dc.apply(env) == 'peers'
    assert '<NetworkInterface address="10.123.0.2"/>' in env[dc.URI_ENV]
    with pytest.raises(ConfigError, match='HLWNET_DDS_INTERFACE must name one address'):
        dc.apply({dc.PEERS_ENV: 'a', dc.INTERFACE_ENV: '10.0.0.1,10.0.0.2'})
    with pytest.raises(ConfigError, match='HLWNET_DDS_INTERFACE: invalid host'):
        dc.apply({dc.PEERS_ENV: 'a', dc.INTERFACE_ENV: '<x>'})


def test_participant_limit_stays_inside_the_port_range(monkeypatch, capsys):
    """150 where the ports fit; lower on the highest domains (ports stop at 65535)."""
    assert dc.participant_limit_for(0) == dc.participant_limit_for(231) == 150
    assert dc.participant_limit_for(232) == 62
    assert dc.participant_limit(dc.loopback_xml(232)) == 62
    monkeypatch.setenv(backend.ENV, 'cyclonedds')
    monkeypatch.setenv('ROS_DOMAIN_ID', '232')
    monkeypatch.delenv('CYCLONEDDS_URI', raising=False)
    assert run_doctor('--no-echo') == 0
    assert 'participant limit  : 62 per host and domain' in capsys.readouterr().out


def test_loopback_xml_has_the_large_graph_settings():
    """Limit 150 (N <= 100 UEs + 20 nodes), 5 s SPDP, 300 s prune delay, no multicast."""
    xml = dc.loopback_xml()
    assert dc.participant_limit(xml) == dc.MAX_PARTICIPANTS == 150
    for part in ('<NetworkInterface address="127.0.0.1"/>', '<Peer address="127.0.0.1"/>',
                 '<ParticipantIndex>auto</ParticipantIndex>', '<SPDPInterval>5s</SPDPInterval>',
                 '<InitialLocatorPruneDelay>300s</InitialLocatorPruneDelay>'):
        assert part in xml


@pytest.mark.parametrize('text, value', [('', 0), ('7', 7), ('232', 232)])
def test_domain_id(text, value):
    """ROS_DOMAIN_ID is honoured (0..232)."""
    assert dc.domain_id({'ROS_DOMAIN_ID': text}) == value


@pytest.mark.parametrize('text', ['-1', '233', 'abc'])
def test_bad_domain_id(text):
    """Out-of-range or non-numeric ROS_DOMAIN_ID is a configuration error."""
    with pytest.raises(ConfigError, match='ROS_DOMAIN_ID'):
        dc.domain_id({'ROS_DOMAIN_ID': text})


def test_ros_discovery_vocabulary_maps_onto_cyclone():
    """ROS_STATIC_PEERS and ROS_AUTOMATIC_DISCOVERY_RANGE mean the same on the fallback."""
    env = {'ROS_STATIC_PEERS': '10.0.0.2;hostb'}
    assert dc.apply(env) == 'peers'
    assert '<Peer address="10.0.0.2"/><Peer address="hostb"/>' in env[dc.URI_ENV]
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'localhost'}
    assert dc.apply(env) == 'loopback' and env[dc.URI_ENV] == dc.loopback_xml(0)
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_DOMAIN_ID': '7'}
    assert dc.apply(env) == 'subnet'
    assert '<AllowMulticast>default' in env[dc.URI_ENV] and '127.0.0.1' not in env[dc.URI_ENV]
    with pytest.raises(ConfigError, match='needs discovery'):
        dc.apply({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'})
    with pytest.raises(ConfigError, match='ROS_AUTOMATIC_DISCOVERY_RANGE must be one of'):
        dc.apply({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LAN'})


def test_rclpy_discovery_stays_on_this_host(tmp_path):
    """LOCALHOST for a plain process; a graph's processes get the loopback profile, no SHM."""
    from hlwnet_ros.middleware import ros_env
    env = {}
    assert ros_env.apply_discovery(env) == 'localhost'
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    for participants in (6, 120):  # small graphs too: LOCALHOST would bring Fast DDS's SHM
        env = {}
        assert ros_env.apply_discovery(env, participants=participants,
                                       profile_dir=tmp_path) == 'profile'
        assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    profile = Path(env['FASTRTPS_DEFAULT_PROFILES_FILE']).read_text()
    assert '<address>127.0.0.1</address>' in profile and '<maxInitialPeersRange>150' in profile
    assert '<useBuiltinTransports>false' in profile and 'SHM' not in profile
    # Fast DDS's default of 100 port tries left the 102nd process of a host deaf
    assert '<mutation_tries>150</mutation_tries>' in profile
    # the kernel's default socket buffers dropped 8 % of a 20-UE graph's datagrams
    assert f'<receiveBufferSize>{ros_env.SOCKET_BUFFER_B}</receiveBufferSize>' in profile
    assert f'<sendBufferSize>{ros_env.SOCKET_BUFFER_B}</sendBufferSize>' in profile
    # a node process started with it (participants unknown) keeps it
    child = dict(env)
    assert ros_env.apply_discovery(child) == 'profile' and child == env
    # the profile written by one run is recognised as ours by the next (rewritten, not 'user')
    assert ros_env.apply_discovery(env, participants=10, profile_dir=tmp_path) == 'profile'
    asked = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}  # this host, room for 120
    assert ros_env.apply_discovery(asked, participants=120, profile_dir=tmp_path) == 'profile'
    peers = {'ROS_STATIC_PEERS': '192.0.2.1'}  # ROS's meaning: this host plus those peers
    assert ros_env.apply_discovery(peers, participants=10) == 'localhost'
    user = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    assert ros_env.apply_discovery(user, participants=120) == 'user' and len(user) == 1
    # a deleted run folder's profile (a process that ran an earlier graph): written anew
    old = tmp_path / 'old' / 'dds' / ros_env.PROFILE_NAME
    gone = {'FASTRTPS_DEFAULT_PROFILES_FILE': str(old),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'}
    assert ros_env.apply_discovery(gone, participants=10, profile_dir=tmp_path / 'new') == \
        'profile'
    assert Path(gone['FASTRTPS_DEFAULT_PROFILES_FILE']).is_file()
    # a user's profile that does not exist: Fast DDS would fall back to multicast, refused
    missing = {'FASTRTPS_DEFAULT_PROFILES_FILE': str(tmp_path / 'mine.xml')}
    with pytest.raises(ConfigError, match='mine.xml: no such file'):
        ros_env.apply_discovery(missing, participants=10)


SOCKET_SIZES = """
import json, os, socket
import rclpy
rclpy.init()
node = rclpy.create_node('socket_buffer_probe')
sizes = []
for fd in os.listdir('/proc/self/fd'):
    try:
        if not os.readlink(f'/proc/self/fd/{fd}').startswith('socket:'):
            continue
        sock = socket.socket(fileno=os.dup(int(fd)))
    except OSError:
        continue
    if sock.type == socket.SOCK_DGRAM:
        sizes.append([sock.getsockopt(socket.SOL_SOCKET, opt)
                      for opt in (socket.SO_RCVBUF, socket.SO_SNDBUF)])
    sock.close()
print(json.dumps(sizes))
os._exit(0)  # rclpy's shutdown adds nothing to check
"""
"""A rclpy process that prints ``[SO_RCVBUF, SO_SNDBUF]`` of each of its UDP sockets."""


@pytest.mark.skipif(not backend.rclpy_available(), reason='the ROS 2 Jazzy wheels are not '
                    'built (make venv)')
def test_rclpy_graph_sockets_get_the_profiles_buffers(tmp_path):
    """Fast DDS applies the profile's buffer sizes: read back from a live process's sockets."""
    import json
    import os
    import subprocess
    import sys
    from hlwnet_ros.middleware import ros_env
    from hlwnet_ros.middleware.testing import domain_for
    limits = {name: int(Path(f'/proc/sys/net/core/{name}').read_text())
              for name in ('rmem_default', 'rmem_max', 'wmem_max')}
    if min(limits['rmem_max'], limits['wmem_max']) <= limits['rmem_default']:
        pytest.skip(f'this kernel grants no buffer above its default ({limits})')
    env = {k: v for k, v in os.environ.items()
           if k not in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    env = ros_env.process_environment(dict(env, ROS_DOMAIN_ID=str(domain_for('sockets'))))
    assert ros_env.apply_discovery(env, participants=10, profile_dir=tmp_path) == 'profile'
    result = subprocess.run([sys.executable, '-c', SOCKET_SIZES], env=env, timeout=120,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-2000:]
    sizes = json.loads(result.stdout.strip().splitlines()[-1])
    # Linux reports twice what it granted, and grants at most rmem_max / wmem_max
    want_rcv = 2 * min(ros_env.SOCKET_BUFFER_B, limits['rmem_max'])
    want_snd = 2 * min(ros_env.SOCKET_BUFFER_B, limits['wmem_max'])
    assert max(rcv for rcv, _ in sizes) == want_rcv, sizes
    assert max(snd for _, snd in sizes) == want_snd, sizes


def test_rclpy_process_environment_skips_the_bootstrap_reexec():
    """Library path, ament prefix and the wheels' guard are set for a node process."""
    import sys
    from hlwnet_ros.middleware import ros_env
    env = ros_env.process_environment({'LD_LIBRARY_PATH': '/x'})
    assert env[ros_env.GUARD] == '1'
    parts = env['LD_LIBRARY_PATH'].split(':')
    assert parts[-1] == '/x' and str(Path(sys.prefix) / 'lib') in parts
    assert sys.prefix in env['AMENT_PREFIX_PATH'].split(':')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_other_ros_installs_are_named():
    """A sourced /opt/ros and a foreign RMW_IMPLEMENTATION are reported."""
    from hlwnet_ros.middleware import ros_env
    notes = ros_env.other_ros_installs({'PYTHONPATH': '/opt/ros/jazzy/lib/python3.12',
                                        'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'})
    assert len(notes) == 2 and 'its rclpy is imported' in notes[0]
    assert 'ship only rmw_fastrtps_cpp' in notes[1]
    assert ros_env.other_ros_installs({}) == []


def test_a_graph_larger_than_a_domain_is_refused():
    """121 participants would reach the next domain's ports: a clear error with a way out."""
    from hlwnet_ros.middleware import ros_env
    ros_env.check_participants(120)  # 100 UEs + 17 APs + sim + recorder + probe
    with pytest.raises(ConfigError, match='use --compose'):
        ros_env.check_participants(121)
