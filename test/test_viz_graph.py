"""The visualizer in a real graph (separate processes, Cyclone DDS on loopback).

One lockstep run with ``--foxglove`` on 127.0.0.1: a plain WebSocket client receives
``/hlwnet/markers`` live; the bag's every marker frame decodes with the Cyclone classes
and with rosidl's, ids are stable, each UE is one sphere per frame in its host's colour,
and every completed handover of ``/hlwnet/handover_events`` has its marker. Then
``hlwnet replay BAG --foxglove`` serves the same frames to the same kind of client.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import differences, engine_summary
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.scenario import PRESETS
from hlwnet_ros.viz.markers import EVENT_NS, KIND_HHO, KIND_VHO, MOVED, NS
from hlwnet_ros.viz.palette import NO_HOST_RGB, ap_rgb

from foxglove_client import Collector, free_port

N_UES = 6


@pytest.fixture(scope='module')
def live_run(tmp_path_factory):
    """The run, what the live client got, and the config."""
    from _pytest.monkeypatch import MonkeyPatch
    from hlwnet_ros.middleware.testing import isolate
    mp = MonkeyPatch()
    isolate(mp, 'test_viz_graph')
    tmp = tmp_path_factory.mktemp('viz')
    msnn = placeholder_msnn(tmp / 'msnn', PRESETS['ji2024'])
    cfg = RunConfig(policy='ms-atcnn', ues=N_UES, speed_mps=3.0, duration_s=2.0, seed=13,
                    policy_options={'msnn_models': str(msnn)})
    port = free_port()
    client = Collector(port, '/hlwnet/markers', want=3)
    client.start()
    try:
        outcome = run_graph(cfg, RunOptions(out_dir=str(tmp / 'run'), step_timeout_s=20.0,
                                            foxglove=('127.0.0.1', port)),
                            log=lambda text: None)
    finally:
        import hlwnet_ros.middleware as mw
        mw.shutdown()
    client.join(timeout=10)
    yield cfg, outcome, client, tmp / 'run'
    mp.undo()


def _marker_array(data):
    from hlwnet_ros.middleware.msg_types import get_message_type
    return get_message_type('visualization_msgs/msg/MarkerArray').deserialize(data)


def _one_sphere_per_ue(array):
    spheres = [m for m in array.markers if m.ns == NS['ue']]
    return sorted(m.id for m in spheres) == list(range(N_UES)) and \
        all(m.type == m.SPHERE for m in spheres)


def test_live_markers_reach_a_websocket_client(live_run):
    """``--foxglove``: the client subscribed and decoded MarkerArrays, one sphere per UE."""
    cfg, outcome, client, _ = live_run
    assert outcome.exit_code == 0, outcome.message
    assert client.error is None, client.error
    assert client.channel['encoding'] == 'cdr'
    assert client.channel['schemaEncoding'] == 'ros2msg'
    assert client.channel['schemaName'] == 'visualization_msgs/msg/MarkerArray'
    assert len(client.payloads) == 3
    for data in client.payloads:
        assert _one_sphere_per_ue(_marker_array(data))


def test_bag_markers_follow_the_run(live_run):
    """Every frame of the bag: stable ids, a sphere per UE in its host's colour, handovers."""
    from hlwnet_ros.bags.reader import BagReader
    cfg, outcome, _, bag_dir = live_run
    assert outcome.exit_code == 0, outcome.message
    # the markers change nothing in the lockstep
    assert differences(outcome.summary, engine_summary(cfg)) == []
    with BagReader(bag_dir) as bag:
        raw = list(bag.raw_messages(['/hlwnet/markers']))
        hosts = {int(m.step): np.asarray(m.association) for _, _, m in
                 bag.messages(['/hlwnet/throughput'])}
        events = [m for _, _, m in bag.messages(['/hlwnet/handover_events'])]
        poses = [m for _, _, m in bag.messages(['/hlwnet/ue_poses'])]
        sat = [m.data for _, _, m in bag.messages(['/hlwnet/satisfaction'])]
    assert len(sat) == cfg.n_steps
    frames = [_marker_array(data) for _, _, _, data in raw]
    assert len(frames) == len(poses) >= cfg.n_steps // 10 + 1
    stable = None
    drawn = {ns: 0 for ns in EVENT_NS}
    for array in frames:
        assert _one_sphere_per_ue(array)
        step = int(round((array.markers[0].header.stamp.sec
                          + array.markers[0].header.stamp.nanosec * 1e-9) / cfg.scenario.step_s))
        for m in array.markers:
            assert m.header.frame_id == 'room'
            if m.ns == NS['ue']:
                host = int(hosts[step][m.id])
                want = NO_HOST_RGB if host < 0 else ap_rgb(host)
                assert (m.color.r, m.color.g, m.color.b) == pytest.approx(want, abs=1e-6)
            if m.ns in drawn:
                drawn[m.ns] += 1
        ids = sorted((m.ns, m.id) for m in array.markers
                     if m.ns not in EVENT_NS + (NS['link'], NS['lost']))
        assert stable is None or ids == stable
        stable = ids
    moved = [e for e in events if e.outcome in MOVED and e.kind in (KIND_HHO, KIND_VHO)]
    assert moved, 'the run made no handover: nothing to check'
    assert drawn[NS['hho']] == sum(e.kind == KIND_HHO for e in moved)
    assert drawn[NS['vho']] == sum(e.kind == KIND_VHO for e in moved)
    assert drawn[NS['failed']] == sum(e.outcome in (1, 2) for e in events)
    _decode_with_rosidl([data for _, _, _, data in raw], frames)


def _decode_with_rosidl(payloads, frames):
    try:
        from rclpy.serialization import deserialize_message
        from visualization_msgs.msg import MarkerArray
    except ImportError:
        return  # no ROS 2 wheels: the Cyclone decoding above is the check
    for data, ours in zip(payloads, frames):
        theirs = deserialize_message(data, MarkerArray)
        assert [(m.ns, m.id, m.type, m.action, m.text) for m in theirs.markers] == \
            [(m.ns, m.id, m.type, m.action, m.text) for m in ours.markers]


def test_replay_serves_the_bag_over_foxglove(live_run):
    """``hlwnet replay BAG --foxglove``: the recorded frames reach a WebSocket client."""
    _, outcome, _, bag_dir = live_run
    assert outcome.exit_code == 0, outcome.message
    port = free_port()
    client = Collector(port, '/hlwnet/markers', want=2, timeout_s=60)
    client.start()
    cmd = [sys.executable, '-m', 'hlwnet_ros', 'replay', str(bag_dir), '--rate', '2',
           '--delay', '3', '--topics', '/hlwnet/markers', '/hlwnet/throughput',
           '--foxglove', f'127.0.0.1:{port}']
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120,
                          env=dict(os.environ))
    client.join(timeout=10)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f'ws://127.0.0.1:{port}' in done.stdout
    assert client.error is None, client.error
    assert len(client.payloads) == 2
    assert all(_one_sphere_per_ue(_marker_array(p)) for p in client.payloads)


def test_layout_paths_resolve_in_the_bag(live_run):
    """Every topic and message path of config/foxglove_layout.json is a real field here."""
    from hlwnet_ros.bags.reader import BagReader
    from layout_paths import load, references, resolve
    _, outcome, _, bag_dir = live_run
    topics, paths, frames = references(load())
    with BagReader(bag_dir) as bag:
        names = set(bag.topic_types())

        def first(topic):
            return next(iter(bag.messages([topic])))[2]
        assert topics <= names
        for path in paths:
            value = resolve(path, names, first)
            if '.' in path.rsplit('/', 1)[-1]:  # a plotted field: a number
                assert isinstance(value, float), path
        marker = first('/hlwnet/markers').markers[0]
        assert frames == {marker.header.frame_id}


def test_plot_marker_frames_from_the_bag(live_run, tmp_path, capsys):
    """``hlwnet plot BAG --marker-frames DIR``: one PNG per frame time of the bag."""
    from hlwnet_ros.bags.reader import BagReader
    from hlwnet_ros.cli.main import main
    _, outcome, _, bag_dir = live_run
    with BagReader(bag_dir) as bag:
        stamps = {(p.header.stamp.sec, p.header.stamp.nanosec)
                  for _, _, p in bag.messages(['/hlwnet/ue_poses'])}
    assert main(['plot', str(bag_dir), '--marker-frames', str(tmp_path / 'frames')]) == 0
    pngs = sorted((tmp_path / 'frames').glob('frame_*.png'))
    assert len(pngs) == len(stamps) and all(p.stat().st_size > 10_000 for p in pngs)
    assert main(['plot', str(bag_dir)]) == 2  # neither --out nor --marker-frames
    assert '--out' in capsys.readouterr().err
