"""Top views drawn from markers alone (hlwnet_ros.viz.marker_frames): pure, no graph."""

import numpy as np

from hlwnet_ros.middleware.msg_types import get_message_type
from hlwnet_ros.scenario import PRESETS
from hlwnet_ros.viz.marker_frames import MarkerState, draw
from hlwnet_ros.viz.markers import NS, FrameInput, HandoverMark, MarkerScene, Room
from hlwnet_ros.viz.palette import ap_rgb


def _frame(scene, step, hosts, events=()):
    pos = np.array([[2.0, 2.0], [8.0, 8.0]])
    return scene.frame(FrameInput(step=step, time_s=step * 0.01, positions=pos,
                                  hosts=np.array(hosts), network_throughput_mbps=1.0,
                                  satisfaction=1.0, events=list(events)))[0]


def test_state_follows_add_delete_and_lifetime():
    """A DELETE removes the marker; a handover marker lives for its lifetime only."""
    scene = MarkerScene(Room.of(PRESETS['ji2024']), get_message_type, lifetime_s=0.5)
    state = MarkerState()
    state.apply(_frame(scene, 0, [0, 5], [HandoverMark(0, 1, 0, 0)]))
    shown = {(m.ns, m.id) for m in state.visible(0)}
    assert (NS['link'], 1) in shown and (NS['hho'], 0) in shown
    state.apply(_frame(scene, 10, [0, -1]))
    shown = {(m.ns, m.id) for m in state.visible(100_000_000)}
    assert (NS['link'], 1) not in shown and (NS['ue'], 1) in shown
    assert (NS['hho'], 0) in shown  # 0.1 s after: still within its 0.5 s
    assert (NS['hho'], 0) not in {(m.ns, m.id) for m in state.visible(600_000_000)}


def test_drawing_shows_the_ue_in_its_hosts_colour(tmp_path):
    """The PNG has the host AP's colour where its UE stands (and it is a real image)."""
    import matplotlib.image as mpimg
    scene = MarkerScene(Room.of(PRESETS['ji2024']), get_message_type)
    state = MarkerState()
    state.apply(_frame(scene, 0, [3, 3]))
    path = draw(state.visible(0), tmp_path / 'f.png')
    img = mpimg.imread(path)[..., :3]
    want = np.array(ap_rgb(3))
    close = np.abs(img - want).max(axis=2) < 0.02
    assert close.sum() > 50  # two UE discs and AP 3's box, at least
    assert img.shape[0] == img.shape[1] == 600
