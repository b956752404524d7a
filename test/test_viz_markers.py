"""The marker core (hlwnet_ros.viz.markers), the palette and the lost-agent rule: pure."""

import json
from pathlib import Path

import numpy as np
import pytest

from hlwnet_ros.scenario import PRESETS
from hlwnet_ros.viz.lost_agents import LostAgents
from hlwnet_ros.viz.markers import (EVENT_NS, FRAME_ID, NS, FrameInput, HandoverMark,
                                    MarkerScene, Room, ap_loads, satisfaction)
from hlwnet_ros.viz.palette import NO_HOST_RGB, PALETTE, ap_rgb


def _cyclone_types(name):
    from hlwnet_ros.middleware.msg_types import get_message_type
    return get_message_type(name)


def _rosidl_types(name):
    import importlib
    pkg, _, cls = name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), cls)


def _backends():
    out = [pytest.param(_cyclone_types, id='cyclone')]
    try:
        import visualization_msgs.msg  # noqa: F401
        out.append(pytest.param(_rosidl_types, id='rosidl'))
    except ImportError:
        pass
    return out


def _input(n=6, step=10, hosts=None, lost=frozenset(), events=()):
    rng = np.random.default_rng(step)
    return FrameInput(step=step, time_s=step * 0.01, positions=rng.uniform(0, 10, (n, 2)),
                      hosts=np.array(hosts if hosts is not None else [0, 1, 16, -1, 5, 5]),
                      network_throughput_mbps=123.0, satisfaction=0.5, lost=lost,
                      velocities=rng.normal(size=(n, 2)), events=list(events))


def _by_ns(array):
    out = {}
    for m in array.markers:
        out.setdefault(m.ns, []).append(m)
    return out


@pytest.fixture
def room():
    return Room.of(PRESETS['ji2024'])


@pytest.mark.parametrize('types', _backends())
def test_frame_has_one_sphere_per_ue_in_its_hosts_colour(room, types):
    """Every UE one sphere in its host's colour; no host and lost UEs grey, lost labelled."""
    scene = MarkerScene(room, types)
    inp = _input(lost=frozenset({4}))
    markers, poses = scene.frame(inp)
    ns = _by_ns(markers)
    spheres = {m.id: m for m in ns[NS['ue']]}
    assert sorted(spheres) == list(range(6))
    for k, m in spheres.items():
        assert m.type == m.SPHERE and m.header.frame_id == FRAME_ID
        host = inp.hosts[k]
        want = NO_HOST_RGB if host < 0 or k == 4 else ap_rgb(host)
        assert (m.color.r, m.color.g, m.color.b) == pytest.approx(want)
        assert (m.pose.position.x, m.pose.position.y) == pytest.approx(tuple(inp.positions[k]))
    assert [m.id for m in ns[NS['lost']]] == [4] and ns[NS['lost']][0].text == 'lost'
    # a line to the host for each served UE: not for host -1 nor for the lost one
    assert sorted(m.id for m in ns[NS['link']]) == [0, 1, 2, 5]
    assert len(poses.poses) == 6 and poses.header.frame_id == FRAME_ID
    assert poses.header.stamp.sec == 0 and poses.header.stamp.nanosec == 100_000_000


@pytest.mark.parametrize('types', _backends())
def test_ids_are_stable_and_delete_only_what_disappeared(room, types):
    """Same (ns, id) set every frame; a link that vanishes gets exactly one DELETE."""
    scene = MarkerScene(room, types)
    first, _ = scene.frame(_input(step=0))
    second, _ = scene.frame(_input(step=10))
    key = sorted((m.ns, m.id) for m in first.markers)
    assert key == sorted((m.ns, m.id) for m in second.markers)
    assert all(m.action == m.ADD for m in second.markers)
    third, _ = scene.frame(_input(step=20, hosts=[0, -1, 16, -1, 5, 5]))
    deletes = [(m.ns, m.id) for m in third.markers if m.action == m.DELETE]
    assert deletes == [(NS['link'], 1)]
    fourth, _ = scene.frame(_input(step=30, hosts=[0, -1, 16, -1, 5, 5]))
    assert not [m for m in fourth.markers if m.action == m.DELETE]


@pytest.mark.parametrize('types', _backends())
def test_handover_markers_by_kind_and_outcome(room, types):
    """HHO a disc, VHO an arrow, failed admission a cube, each its own id, with a lifetime."""
    scene = MarkerScene(room, types, lifetime_s=1.5)
    events = [HandoverMark(0, 1, 0, 1), HandoverMark(1, 2, 0, 16), HandoverMark(2, 1, 1, 3),
              HandoverMark(3, 0, 0, 2), HandoverMark(4, 2, 3, 16), HandoverMark(5, 1, 2, 5)]
    markers, _ = scene.frame(_input(events=events))
    ns = _by_ns(markers)
    assert [m.type for m in ns[NS['hho']]] == [ns[NS['hho']][0].CYLINDER]
    assert [m.type for m in ns[NS['vho']]] == [ns[NS['vho']][0].ARROW] * 2
    assert len(ns[NS['failed']]) == 2  # rejected and timed out; the initial one is not drawn
    ids = [m.id for n in EVENT_NS for m in ns[n]]
    assert sorted(ids) == list(range(5))
    for n in EVENT_NS:
        for m in ns[n]:
            assert (m.lifetime.sec, m.lifetime.nanosec) == (1, 500_000_000)
    again, _ = scene.frame(_input(step=20, events=[HandoverMark(0, 1, 0, 2)]))
    assert [m.id for m in _by_ns(again)[NS['hho']]] == [5]


@pytest.mark.parametrize('types', _backends())
def test_ap_colour_fixed_and_load_in_opacity_and_label(room, types):
    """The AP keeps its colour whatever its load; the footprint's alpha and label follow it."""
    scene = MarkerScene(room, types)
    light, _ = scene.frame(_input(hosts=[0, 1, 1, 1, 1, 1]))
    heavy, _ = scene.frame(_input(hosts=[1, 1, 1, 1, 1, 1]))
    fp = {id_: {m.id: m for m in _by_ns(a)[NS['footprint']]} for id_, a in
          (('light', light), ('heavy', heavy))}
    assert 16 not in fp['light']  # the WiFi AP has no footprint
    a_l, a_h = fp['light'][1], fp['heavy'][1]
    assert (a_l.color.r, a_l.color.g, a_l.color.b) == (a_h.color.r, a_h.color.g, a_h.color.b)
    assert a_h.color.a > a_l.color.a
    assert a_l.scale.x == pytest.approx(2 * 3.0 * np.tan(np.radians(60.0)))
    labels = {m.id: m.text for m in _by_ns(heavy)[NS['ap_label']]}
    assert labels[1] == 'AP 1: 6' and labels[0] == 'AP 0: 0' and labels[16] == 'WiFi: 0'
    (status,) = _by_ns(heavy)[NS['status']]
    assert '123.0 Mbps' in status.text and '0.500' in status.text


def test_frames_serialize_on_the_cyclone_codecs(room):
    """A frame survives the backend's CDR round trip."""
    scene = MarkerScene(room, _cyclone_types)
    markers, poses = scene.frame(_input(events=[HandoverMark(0, 1, 0, 1)]))
    for msg in (markers, poses):  # (colours are float32 on the wire: compare the bytes)
        data = msg.serialize()
        back = type(msg).deserialize(data)
        assert back.serialize() == data
    back = type(markers).deserialize(markers.serialize())
    assert [(m.ns, m.id, m.type, m.text) for m in back.markers] == \
        [(m.ns, m.id, m.type, m.text) for m in markers.markers]


def test_schema_hashes_equal_the_wheels(room):
    """The Cyclone registry's RIHS01 hashes of MarkerArray and PoseArray are the wheels'."""
    import sys
    from hlwnet_ros.middleware.msg_types import registry
    shares = [Path(sys.prefix) / 'share', Path(__file__).resolve().parents[2] / 'main' /
              '.venv' / 'share']
    found = 0
    for typename in ('visualization_msgs/msg/MarkerArray', 'geometry_msgs/msg/PoseArray',
                     'visualization_msgs/msg/Marker', 'std_msgs/msg/Float64'):
        pkg, _, name = typename.split('/')
        for share in shares:
            path = share / pkg / 'msg' / f'{name}.json'
            if path.is_file():
                wheel = json.loads(path.read_text())['type_hashes'][0]
                assert wheel['type_name'] == typename
                assert registry().type_hash(typename) == wheel['hash_string']
                found += 1
                break
    if not found:
        pytest.skip('no ROS 2 message wheels (share/*/msg/*.json) installed')
    assert found == 4


def test_palette_is_tab20_without_greys():
    """The AP palette is matplotlib's tab20 minus its greys, in order; APs wrap around."""
    from matplotlib import colormaps
    tab20 = [colormaps['tab20'](i)[:3] for i in range(20)]
    expected = [c for i, c in enumerate(tab20) if i not in (14, 15)]
    assert np.allclose(PALETTE, expected, atol=1 / 255)
    assert ap_rgb(len(PALETTE)) == ap_rgb(0)
    assert NO_HOST_RGB not in PALETTE
    from hlwnet_ros.bags.plots import ap_colours
    assert np.allclose(ap_colours(17)[:, :3], PALETTE[:17])


def test_satisfaction_and_loads():
    """Per-step satisfaction min(thr / R, 1) averaged; loads skip lost UEs and host -1."""
    assert satisfaction([5.0, 20.0, 0.0], [10.0, 10.0, 10.0]) == pytest.approx(0.5)
    assert list(ap_loads([0, 0, 2, -1, 2], 3, lost={4})) == [2, 0, 1]


def test_lost_agents_only_once_the_simulator_went_on():
    """Silent past the timeout and overtaken by the served steps: lost, for good."""
    watch = LostAgents(3, timeout_s=2.0, now=0.0)
    for k in range(3):
        watch.heard(k, 0, 0.5)
    watch.served(0)
    assert watch.lost(now=10.0) == frozenset()  # everyone waits: nobody is lost
    watch.heard(0, 1, 10.0)
    watch.heard(1, 1, 10.0)
    watch.served(1)
    watch.served(2)
    assert watch.lost(now=10.1) == frozenset({2})
    watch.heard(2, 5, 11.0)
    assert watch.lost(now=11.0) == frozenset({2})


def test_marker_cost_pair_figures():
    """The bench's pair figures: the visualizer's share and the graph's overhead."""
    from hlwnet_ros.bench.graph import _marker_pair
    from hlwnet_ros.graph.orchestrator import RunOutcome

    def outcome(cpu, vis=None, frames=0, code=0):
        by_kind = {'room_sim': cpu - (vis or 0.0)}
        if vis is not None:
            by_kind['visualizer'] = vis
        summary = {'graph': {'run_cpu_s': cpu, 'run_cpu_s_by_kind': by_kind},
                   'messages_by_topic': {'/hlwnet/markers': frames}}
        return RunOutcome(code, summary, 'ok', [])
    pair = _marker_pair(outcome(104.0, vis=2.6, frames=101), outcome(100.0))
    assert pair['ok'] and pair['marker_cpu_share'] == pytest.approx(2.6 / 104.0)
    assert pair['graph_cpu_overhead'] == pytest.approx(0.04)
    assert pair['visualizer_us_per_frame'] == pytest.approx(2.6e6 / 101)
    assert not _marker_pair(outcome(104.0, 2.6, 101, code=3), outcome(100.0))['ok']
