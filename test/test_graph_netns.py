"""The graph across two hosts: two network namespaces joined by a veth pair.

The test makes namespaces A and B itself (``ip netns`` + a veth pair, 10.123.0.1/24 in A and
10.123.0.2/24 in B) and removes them afterwards; DDS in each is configured for its own
address and the two peers only (``HLWNET_DDS_PEERS`` / ``HLWNET_DDS_INTERFACE``), so the
traffic stays between the two namespaces; on rclpy a Fast DDS profile per namespace does
the same (UDPv4 on its own address, both addresses as initial peers, no multicast, and no
shared-memory transport: /dev/shm is common to both namespaces, and would carry the traffic
past the veth). The simulator, the APs and the recorder run in A, the UE agents in B:
every channel state, decision and handover crosses the veth. Each test runs once per
available middleware backend.
Without the privilege to make namespaces the tests skip and say why. The real-network
delay variant needs ``tc netem``, which many kernels (this project's machines included)
do not have; it skips then.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.middleware.testing import available_backends, domain_for
from hlwnet_ros.scenario import PRESETS

ADDRESS_A, ADDRESS_B = '10.123.0.1', '10.123.0.2'
NETEM_DELAY_MS = 5
HOST_PROFILE = '''<?xml version="1.0" encoding="UTF-8"?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>veth_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>{own}</address></interfaceWhiteList>
      <maxInitialPeersRange>60</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="netns_host" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>veth_udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList><locator/></metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>{a}</address></udpv4></locator>
          <locator><udpv4><address>{b}</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
'''
"""Fast DDS on one namespace's address only, both namespaces as unicast peers."""


def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


def _why_no_namespaces():
    if sys.platform != 'linux' or shutil.which('ip') is None:
        return 'needs Linux with iproute2 (`ip`)'
    probe = f'hlwprobe{os.getpid()}'
    made = _ip('netns', 'add', probe, check=False)
    if made.returncode != 0:
        return f'cannot make a network namespace here: {made.stderr.strip()}'
    _ip('netns', 'del', probe, check=False)
    return None


WHY = _why_no_namespaces()
pytestmark = pytest.mark.skipif(WHY is not None, reason=str(WHY))


@pytest.fixture
def two_hosts():
    """Namespaces A and B with a veth pair between them; removed afterwards."""
    tag = f'{os.getpid() % 100000}'
    ns_a, ns_b, veth_a, veth_b = f'hlwA{tag}', f'hlwB{tag}', f'hva{tag}', f'hvb{tag}'
    try:
        _ip('netns', 'add', ns_a)
        _ip('netns', 'add', ns_b)
        _ip('link', 'add', veth_a, 'netns', ns_a, 'type', 'veth', 'peer', 'name', veth_b,
            'netns', ns_b)
        for ns, dev, address in ((ns_a, veth_a, ADDRESS_A), (ns_b, veth_b, ADDRESS_B)):
            _ip('-n', ns, 'addr', 'add', f'{address}/24', 'dev', dev)
            _ip('-n', ns, 'link', 'set', dev, 'up')
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
        yield {'a': ns_a, 'b': ns_b, 'veth_a': veth_a, 'veth_b': veth_b}
    finally:
        for ns in (ns_a, ns_b):  # the veth pair goes with its namespaces
            _ip('netns', 'del', ns, check=False)


@pytest.fixture(params=available_backends())
def backend(request):
    """Each available middleware backend in turn."""
    return request.param


def _run_split(two_hosts, tmp_path, request, backend, **flags):
    """The driver inside A (agents in B); returns (driver.json, summary.json)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_for(request.node.name)),
               HLWNET_MIDDLEWARE=backend,
               HLWNET_DDS_PEERS=f'{ADDRESS_A},{ADDRESS_B}', HLWNET_DDS_INTERFACE=ADDRESS_A)
    env.pop('CYCLONEDDS_URI', None)
    driver = Path(__file__).with_name('netns_driver.py')
    argv = ['ip', 'netns', 'exec', two_hosts['a'], sys.executable, str(driver), '--out',
            str(tmp_path), '--netns-b', two_hosts['b'], '--address-b', ADDRESS_B]
    if backend == 'rclpy':
        profiles = {}
        for side, own in (('a', ADDRESS_A), ('b', ADDRESS_B)):
            profiles[side] = tmp_path / f'fastdds_{side}.xml'
            profiles[side].write_text(HOST_PROFILE.format(own=own, a=ADDRESS_A, b=ADDRESS_B))
        env.update(FASTRTPS_DEFAULT_PROFILES_FILE=str(profiles['a']),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='SYSTEM_DEFAULT')  # the profile governs
        env.pop('ROS_STATIC_PEERS', None)
        argv += ['--profile-b', str(profiles['b'])]
    for key, value in flags.items():
        argv += [f'--{key}', str(value)]
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads((tmp_path / 'driver.json').read_text())
    assert report['exit_code'] == 0, report['message']
    assert report['agents'] and all(c[:4] == ['ip', 'netns', 'exec', two_hosts['b']]
                                    for c in report['agents'])
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    return report, summary


def test_a_lockstep_graph_split_across_two_namespaces_equals_the_engine(
        two_hosts, tmp_path, request, backend):
    """Simulator and APs in A, 4 UE agents in B, 2 s of MS-ATCNN: the engine's numbers."""
    report, summary = _run_split(two_hosts, tmp_path, request, backend)
    cfg = RunConfig(policy='ms-atcnn', ues=4, speed_mps=3.0, duration_s=2.0, seed=5,
                    policy_options={'msnn_models': str(
                        placeholder_msnn(tmp_path / 'engine_msnn', PRESETS['ji2024']))})
    assert differences(summary, engine_summary(cfg)) == []
    assert summary['graph']['complete'] and summary['lost_messages'] == 0
    assert summary['handovers']['total'] > 0  # admissions crossed the veth and came back
    assert len(report['agents']) == 4
    assert summary['graph']['middleware']['backend'] == backend


def _netem_missing(ns, dev):
    added = subprocess.run(['ip', 'netns', 'exec', ns, 'tc', 'qdisc', 'add', 'dev', dev,
                            'root', 'netem', 'delay', f'{NETEM_DELAY_MS}ms'],
                           capture_output=True, text=True)
    return None if added.returncode == 0 else (added.stderr.strip() or 'tc failed')


def test_realtime_signalling_over_a_delayed_link(two_hosts, tmp_path, request, backend):
    """With 5 ms of netem each way, every handover leg across the link takes >= 5 ms."""
    if shutil.which('tc') is None:
        pytest.skip('no tc (iproute2) here')
    for ns, dev in ((two_hosts['a'], two_hosts['veth_a']),
                    (two_hosts['b'], two_hosts['veth_b'])):
        missing = _netem_missing(ns, dev)
        if missing:
            pytest.skip(f'tc netem is not available here: {missing}')
    _, summary = _run_split(two_hosts, tmp_path, request, backend, mode='realtime',
                            duration=3.0)
    legs = summary['signalling_latency_ms']
    assert summary['graph']['complete'] and summary['signalling_attempts'] > 0
    assert legs['request']['p50'] >= NETEM_DELAY_MS  # UE (B) -> target AP (A)
    assert legs['response']['p50'] >= NETEM_DELAY_MS  # target AP (A) -> UE (B)
    assert legs['end_to_end']['p50'] >= 3 * NETEM_DELAY_MS  # request, response, release
