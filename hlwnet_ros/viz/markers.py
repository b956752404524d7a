"""The run drawn as ROS markers: one ``MarkerArray`` and one ``PoseArray`` per frame.

Pure: :class:`MarkerScene` turns what a frame knows (:class:`FrameInput`: the UEs'
positions and hosts, throughput, satisfaction, lost agents, the handover attempts since
the last frame) into ``visualization_msgs/msg/MarkerArray`` and
``geometry_msgs/msg/PoseArray`` messages of whichever classes it is given (the Cyclone
backend's or rosidl's), all in frame ``room`` (z up, metres). Namespaces and ids
(:data:`NS`) are stable across frames: AP ``a`` is id ``a`` in every AP namespace, UE ``k``
id ``k`` in every UE namespace. A marker that existed in the last frame and no longer does
(a UE's link once it has no host) gets one ``DELETE``; handover markers expire by their
``lifetime`` instead and each attempt has its own id (its rank among the run's attempts).

Colours: each AP its identity colour (:mod:`.palette`) in every frame; its load (the UEs
it hosts) is the opacity of its floor footprint and the number on its label. A UE is its
host's colour, grey with no host (-1) or once its agent is lost (then also labelled
"lost"). A horizontal handover (LiFi to LiFi) is a flat disc in the target's colour, a
vertical one (to or from WiFi) an upward arrow; a rejected or timed-out admission a dark
red cube.

The LiFi footprint is the floor disc inside the LED's semi-angle (half-power cone):
radius ``(ap height - UE height) * tan(led_semi_angle_deg)``.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from hlwnet_ros.viz.palette import NO_HOST_RGB, ap_rgb

FRAME_ID = 'room'
"""Fixed frame of every marker and pose (choose it in RViz / Foxglove)."""

NS = {'floor': 'room_floor', 'walls': 'room_walls', 'ap': 'ap', 'footprint': 'ap_footprint',
      'ap_label': 'ap_label', 'ue': 'ue', 'link': 'ue_link', 'lost': 'ue_lost',
      'hho': 'handover_horizontal', 'vho': 'handover_vertical',
      'failed': 'admission_failed', 'status': 'status'}
"""Marker namespaces."""

EVENT_NS = (NS['hho'], NS['vho'], NS['failed'])
"""Namespaces of the short-lived handover markers (one id per attempt)."""

KIND_HHO, KIND_VHO = 1, 2
"""``HandoverEvent.kind`` of a horizontal and a vertical handover."""
MOVED = (0, 3)
"""``HandoverEvent`` outcomes after which the UE is at the target (completed, release
failed): the handovers the metrics count."""
FAILED = (1, 2)
"""Outcomes of an admission that did not happen (rejected, timed out)."""

FULL_LOAD_UES = 8
"""UEs at which a footprint is drawn at full opacity (its label gives the number)."""
UE_DIAMETER_M = 0.25
FAILED_RGB = (0.55, 0.0, 0.0)
TEXT_RGB = (1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Room:
    """The static part of the scene (from the scenario)."""

    length_m: float
    width_m: float
    height_m: float
    ap_positions: np.ndarray
    """(A, 3) metres."""
    wifi_index: int
    ue_height_m: float
    footprint_radius_m: float

    @classmethod
    def of(cls, scenario) -> 'Room':
        """The room of a :class:`~hlwnet_ros.scenario.Scenario`."""
        from hlwnet_ros.physics.geometry import ap_positions
        drop = scenario.lifi_height_m - scenario.ue_height_m
        return cls(float(scenario.room_length_m), float(scenario.room_width_m),
                   float(scenario.room_height_m), np.asarray(ap_positions(scenario), float),
                   int(scenario.wifi_index), float(scenario.ue_height_m),
                   float(drop * math.tan(math.radians(scenario.led_semi_angle_deg))))

    @property
    def n_aps(self) -> int:
        """Number of APs."""
        return len(self.ap_positions)


@dataclass(frozen=True)
class HandoverMark:
    """One finished handover attempt to draw (from a ``HandoverEvent``)."""

    ue: int
    kind: int
    outcome: int
    to_ap: int

    @classmethod
    def of(cls, msg) -> 'HandoverMark':
        """From a ``hlwnet_msgs/HandoverEvent``."""
        return cls(int(msg.ue_id), int(msg.kind), int(msg.outcome), int(msg.to_ap))

    @property
    def drawn(self) -> bool:
        """Whether it gets a marker (initial associations do not)."""
        return (self.outcome in MOVED and self.kind in (KIND_HHO, KIND_VHO)) or \
            self.outcome in FAILED


@dataclass
class FrameInput:
    """What one frame shows."""

    step: int
    time_s: float
    positions: np.ndarray
    """(N, 2) UE positions, metres."""
    hosts: np.ndarray
    """(N,) host AP of each UE for the step; -1 none."""
    network_throughput_mbps: float
    satisfaction: float
    lost: frozenset = frozenset()
    """UEs whose agent was declared lost."""
    velocities: np.ndarray = None
    """(N, 2) m/s, for the poses' heading (``None``: heading along x)."""
    events: list = field(default_factory=list)
    """:class:`HandoverMark` of the attempts finished since the last frame."""


def satisfaction(throughput_mbps, rates_mbps) -> float:
    """Mean over UEs of ``min(throughput / R, 1)`` for one step (MODEL.md)."""
    thr = np.asarray(throughput_mbps, dtype=float)
    return float(np.mean(np.minimum(thr / np.asarray(rates_mbps, dtype=float), 1.0)))


def ap_loads(hosts, n_aps: int, lost=()) -> np.ndarray:
    """(A,) UEs each AP hosts (UEs of lost agents and without a host not counted)."""
    hosts = np.asarray(hosts, dtype=np.int64).copy()
    if lost:
        hosts[list(lost)] = -1
    hosts = hosts[(hosts >= 0) & (hosts < n_aps)]
    return np.bincount(hosts, minlength=n_aps)


class MarkerScene:
    """Builds the frames of one run (keeps what the last frame showed, for ``DELETE``).

    Args:
        room: the :class:`Room`.
        msg_type: ``name -> message class`` (``pkg/msg/Name``) of the backend in use.
        lifetime_s: how long a handover marker stays.
    """

    def __init__(self, room: Room, msg_type, lifetime_s: float = 1.0):
        self.room = room
        self.lifetime_s = float(lifetime_s)
        names = {'Marker': 'visualization_msgs/msg/Marker',
                 'MarkerArray': 'visualization_msgs/msg/MarkerArray',
                 'Pose': 'geometry_msgs/msg/Pose', 'PoseArray': 'geometry_msgs/msg/PoseArray',
                 'Point': 'geometry_msgs/msg/Point', 'Quaternion': 'geometry_msgs/msg/Quaternion',
                 'Vector3': 'geometry_msgs/msg/Vector3', 'ColorRGBA': 'std_msgs/msg/ColorRGBA',
                 'Header': 'std_msgs/msg/Header', 'Time': 'builtin_interfaces/msg/Time',
                 'Duration': 'builtin_interfaces/msg/Duration'}
        self.t = type('MsgTypes', (), {k: msg_type(v) for k, v in names.items()})
        self._shown = set()
        self._events_drawn = 0

    # --- message helpers -------------------------------------------------------------------
    def _point(self, x, y, z):
        return self.t.Point(x=float(x), y=float(y), z=float(z))

    def _colour(self, rgb, alpha=1.0):
        return self.t.ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]),
                                a=float(alpha))

    def _pose(self, x, y, z, quat=(0.0, 0.0, 0.0, 1.0)):
        q = self.t.Quaternion(x=float(quat[0]), y=float(quat[1]), z=float(quat[2]),
                              w=float(quat[3]))
        return self.t.Pose(position=self._point(x, y, z), orientation=q)

    def _marker(self, header, ns, mid, mtype, pose, scale, colour, **extra):
        M = self.t.Marker
        sx, sy, sz = scale
        return M(header=header, ns=ns, id=int(mid), type=mtype, action=M.ADD, pose=pose,
                 scale=self.t.Vector3(x=float(sx), y=float(sy), z=float(sz)), color=colour,
                 **extra)

    def header(self, time_s: float):
        """``std_msgs/Header`` in frame ``room`` at sim time ``time_s``."""
        sec, ns = divmod(int(round(time_s * 1e9)), 1_000_000_000)  # as the nodes' step stamps
        return self.t.Header(stamp=self.t.Time(sec=sec, nanosec=ns), frame_id=FRAME_ID)

    # --- the frame ---------------------------------------------------------------------------
    def frame(self, inp: FrameInput):
        """``(MarkerArray, PoseArray)`` of one frame."""
        header = self.header(inp.time_s)
        markers = self._room(header) + self._aps(header, inp) + self._ues(header, inp)
        markers.append(self._status(header, inp))
        now = {(m.ns, m.id) for m in markers}
        M = self.t.Marker
        gone = sorted(self._shown - now)
        markers += [M(header=header, ns=ns, id=int(mid), action=M.DELETE) for ns, mid in gone]
        self._shown = now
        markers += self._events(header, inp)
        return self.t.MarkerArray(markers=markers), self.poses(header, inp)

    def poses(self, header, inp: FrameInput):
        """``PoseArray`` of the UEs (heading from their velocity)."""
        z = self.room.ue_height_m
        poses = []
        for k, (x, y) in enumerate(np.asarray(inp.positions, dtype=float)):
            yaw = 0.0 if inp.velocities is None else \
                math.atan2(inp.velocities[k][1], inp.velocities[k][0])
            poses.append(self._pose(x, y, z, (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))))
        return self.t.PoseArray(header=header, poses=poses)

    def _room(self, header):
        r, M = self.room, self.t.Marker
        L, W, H = r.length_m, r.width_m, r.height_m
        floor = self._marker(header, NS['floor'], 0, M.CUBE, self._pose(L / 2, W / 2, -0.01),
                             (L, W, 0.02), self._colour((0.75, 0.75, 0.75), 0.35))
        corners = [(0, 0), (L, 0), (L, W), (0, W)]
        pts = []
        for i, (x, y) in enumerate(corners):
            nx, ny = corners[(i + 1) % 4]
            for z in (0.0, H):  # floor and ceiling edges
                pts += [self._point(x, y, z), self._point(nx, ny, z)]
            pts += [self._point(x, y, 0.0), self._point(x, y, H)]  # the vertical edge
        walls = self._marker(header, NS['walls'], 0, M.LINE_LIST, self._pose(0, 0, 0),
                             (0.02, 0.0, 0.0), self._colour((0.6, 0.6, 0.6), 1.0), points=pts)
        return [floor, walls]

    def _aps(self, header, inp: FrameInput):
        r, M = self.room, self.t.Marker
        loads = ap_loads(inp.hosts, r.n_aps, inp.lost)
        out = []
        for a, (x, y, z) in enumerate(r.ap_positions):
            rgb = ap_rgb(a)
            wifi = a == r.wifi_index
            if wifi:
                out.append(self._marker(header, NS['ap'], a, M.CYLINDER, self._pose(x, y, z),
                                        (0.3, 0.3, 0.4), self._colour(rgb)))
            else:
                out.append(self._marker(header, NS['ap'], a, M.CUBE,
                                        self._pose(x, y, z - 0.025), (0.3, 0.3, 0.05),
                                        self._colour(rgb)))
                alpha = 0.08 + 0.5 * min(loads[a], FULL_LOAD_UES) / FULL_LOAD_UES
                d = 2 * r.footprint_radius_m
                out.append(self._marker(header, NS['footprint'], a, M.CYLINDER,
                                        self._pose(x, y, r.ue_height_m + 0.005), (d, d, 0.01),
                                        self._colour(rgb, alpha)))
            label = f'{"WiFi" if wifi else f"AP {a}"}: {loads[a]}'
            out.append(self._marker(header, NS['ap_label'], a, M.TEXT_VIEW_FACING,
                                    self._pose(x, y, z + 0.3), (0.0, 0.0, 0.25),
                                    self._colour(rgb), text=label))
        return out

    def _ues(self, header, inp: FrameInput):
        r, M = self.room, self.t.Marker
        z = r.ue_height_m + UE_DIAMETER_M / 2
        out = []
        d = UE_DIAMETER_M
        for k, (x, y) in enumerate(np.asarray(inp.positions, dtype=float)):
            host = int(inp.hosts[k])
            lost = k in inp.lost
            served = 0 <= host < r.n_aps and not lost
            rgb = ap_rgb(host) if served else NO_HOST_RGB
            out.append(self._marker(header, NS['ue'], k, M.SPHERE, self._pose(x, y, z),
                                    (d, d, d), self._colour(rgb)))
            if served:
                ap = r.ap_positions[host]
                out.append(self._marker(header, NS['link'], k, M.LINE_LIST, self._pose(0, 0, 0),
                                        (0.015, 0.0, 0.0), self._colour(rgb, 0.6),
                                        points=[self._point(x, y, z), self._point(*ap)]))
            if lost:
                out.append(self._marker(header, NS['lost'], k, M.TEXT_VIEW_FACING,
                                        self._pose(x, y, z + 0.3), (0.0, 0.0, 0.2),
                                        self._colour(NO_HOST_RGB), text='lost'))
        return out

    def _status(self, header, inp: FrameInput):
        r, M = self.room, self.t.Marker
        text = (f't = {inp.time_s:.2f} s   network {inp.network_throughput_mbps:.1f} Mbps   '
                f'satisfaction {inp.satisfaction:.3f}')
        return self._marker(header, NS['status'], 0, M.TEXT_VIEW_FACING,
                            self._pose(r.length_m / 2, -0.6, r.height_m + 0.6), (0.0, 0.0, 0.35),
                            self._colour(TEXT_RGB), text=text)

    def _events(self, header, inp: FrameInput):
        M, r = self.t.Marker, self.room
        life_sec = int(self.lifetime_s)
        life = self.t.Duration(sec=life_sec, nanosec=int(round((self.lifetime_s - life_sec)
                                                               * 1e9)))
        out = []
        for ev in inp.events:
            if not ev.drawn:
                continue
            x, y = np.asarray(inp.positions[ev.ue], dtype=float)
            mid = self._events_drawn
            self._events_drawn += 1
            if ev.outcome in FAILED:
                out.append(self._marker(header, NS['failed'], mid, M.CUBE,
                                        self._pose(x, y, r.ue_height_m + 0.5), (0.2, 0.2, 0.2),
                                        self._colour(FAILED_RGB), lifetime=life))
            elif ev.kind == KIND_HHO:
                out.append(self._marker(header, NS['hho'], mid, M.CYLINDER,
                                        self._pose(x, y, r.ue_height_m + 0.01), (0.7, 0.7, 0.02),
                                        self._colour(ap_rgb(ev.to_ap), 0.8), lifetime=life))
            else:  # an arrow points along its x axis: turn it to +z (-90 degrees about y)
                up = (0.0, -math.sqrt(0.5), 0.0, math.sqrt(0.5))
                out.append(self._marker(header, NS['vho'], mid, M.ARROW,
                                        self._pose(x, y, r.ue_height_m, up), (0.9, 0.08, 0.08),
                                        self._colour(ap_rgb(ev.to_ap)), lifetime=life))
        return out
