"""Messages <-> numpy: what the nodes send and receive, as the pure core's arrays.

Kept free of the physics modules (and so of numba): UE agents and APs import it. A
:class:`NetworkState` has the attributes of :class:`~hlwnet_ros.engine.world.WorldState`,
so it feeds :class:`~hlwnet_ros.engine.observation.ObservationBuilder` unchanged; the
float64 arrays travel bit for bit, so a decision on a received snapshot equals the
engine's decision on its own state.
"""

import array
from dataclasses import dataclass

import numpy as np

from hlwnet_ros.middleware.cdr import CdrError
from hlwnet_ros.middleware.clock import from_msg, to_msg
from hlwnet_ros.middleware.validation import check_message
from hlwnet_ros.policies.base import Observation

NS_PER_S = 1_000_000_000


def f64_seq(values) -> array.array:
    """A ``float64[]`` field value as both backends take it: ``array.array('d')``.

    rosidl's message classes accept only an ``array.array`` of the right type code or a
    sequence of floats (not a numpy array, nor a 2-D one); the bytes are copied once, so
    2-D input is flattened row-major and values travel bit for bit.
    """
    return array.array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())


def i32_seq(values) -> array.array:
    """An ``int32[]`` field value (``array.array('i')``; see :func:`f64_seq`)."""
    return array.array('i', np.ascontiguousarray(values, dtype=np.int32).tobytes())


def u8_seq(values) -> array.array:
    """A ``uint8[]`` field value (``array.array('B')``; see :func:`f64_seq`)."""
    return array.array('B', np.ascontiguousarray(values, dtype=np.uint8).tobytes())


def step_ns(step: int, step_s: float) -> int:
    """Simulation time of ``step`` in nanoseconds."""
    return int(round(step * step_s * NS_PER_S))


def stamp(step: int, step_s: float, time_type):
    """``builtin_interfaces/Time`` of ``step``."""
    return to_msg(step_ns(step, step_s), time_type)


@dataclass
class NetworkState:
    """The network at one step as a snapshot carries it (a ``WorldState`` look-alike)."""

    step: int
    time_s: float
    positions: np.ndarray
    velocities: np.ndarray
    sinr_db: np.ndarray
    capacity_mbps: np.ndarray
    rates_mbps: np.ndarray
    association: np.ndarray


def snapshot_msg(msg_type, state, association, time_msg):
    """A ``NetworkSnapshot`` of a world state and the association in effect."""
    n_ues, n_aps = state.sinr_db.shape
    return msg_type(stamp=time_msg, step=state.step, n_ues=n_ues, n_aps=n_aps,
                    sinr_db=f64_seq(state.sinr_db), capacity_mbps=f64_seq(state.capacity_mbps),
                    rates_mbps=f64_seq(state.rates_mbps), association=i32_seq(association),
                    positions_m=f64_seq(state.positions),
                    velocities_mps=f64_seq(state.velocities))


def snapshot_state(msg) -> NetworkState:
    """The :class:`NetworkState` of a received ``NetworkSnapshot``."""
    n, a = int(msg.n_ues), int(msg.n_aps)
    return NetworkState(
        step=int(msg.step), time_s=from_msg(msg.stamp) / NS_PER_S,
        positions=np.asarray(msg.positions_m, dtype=float).reshape(n, 2),
        velocities=np.asarray(msg.velocities_mps, dtype=float).reshape(n, 2),
        sinr_db=np.asarray(msg.sinr_db, dtype=float).reshape(n, a),
        capacity_mbps=np.asarray(msg.capacity_mbps, dtype=float).reshape(n, a),
        rates_mbps=np.asarray(msg.rates_mbps, dtype=float),
        association=np.asarray(msg.association, dtype=np.int64))


def channel_state_msg(msg_type, state, ue: int, host: int, time_msg):
    """The ``ChannelState`` of UE ``ue`` in a world state."""
    x, y = state.positions[ue]
    vx, vy = state.velocities[ue]
    return msg_type(stamp=time_msg, step=state.step, ue_id=ue, n_aps=state.sinr_db.shape[1],
                    sinr_db=f64_seq(state.sinr_db[ue]),
                    capacity_mbps=f64_seq(state.capacity_mbps[ue]),
                    rate_mbps=float(state.rates_mbps[ue]), x_m=float(x), y_m=float(y),
                    vx_mps=float(vx), vy_mps=float(vy), host_ap=int(host))


@dataclass
class UeRow:
    """One UE's row of the network state (from its ChannelState or its UeFeedback)."""

    sinr_db: np.ndarray
    rate_mbps: float
    position: tuple
    velocity: tuple


def channel_row(msg) -> UeRow:
    """The row a ``ChannelState`` carries."""
    return UeRow(np.asarray(msg.sinr_db, dtype=float), float(msg.rate_mbps),
                 (float(msg.x_m), float(msg.y_m)), (float(msg.vx_mps), float(msg.vy_mps)))


feedback_row = channel_row  # UeFeedback carries the same fields


def observation(step: int, time_s: float, rows, association, capacity_fn) -> Observation:
    """An :class:`Observation` from per-UE rows (``rows[j]`` is a :class:`UeRow`).

    Args:
        step: step of the decision.
        time_s: its simulation time.
        rows: one :class:`UeRow` per UE, in UE order.
        association: (N,) hosts in effect.
        capacity_fn: ``sinr_db (N, A) -> capacity (N, A)`` (the scenario's capacity model).
    """
    sinr = np.array([r.sinr_db for r in rows], dtype=float)
    return Observation(step=step, time_s=time_s, sinr_db=sinr, capacity_mbps=capacity_fn(sinr),
                       rates_mbps=np.array([r.rate_mbps for r in rows], dtype=float),
                       association=np.array(association, dtype=np.int64),
                       positions=np.array([r.position for r in rows], dtype=float),
                       velocities=np.array([r.velocity for r in rows], dtype=float))


def own_row_observation(step: int, time_s: float, channel, n_ues: int) -> Observation:
    """An observation holding only one UE's row, from its ``ChannelState`` (others zero).

    For the policies that read nothing but the deciding UE's own row (SSS, SSS-TTT).
    """
    k, n_aps = int(channel.ue_id), int(channel.n_aps)
    sinr, cap = np.zeros((n_ues, n_aps)), np.zeros((n_ues, n_aps))
    sinr[k], cap[k] = channel.sinr_db, channel.capacity_mbps
    rates = np.ones(n_ues)
    rates[k] = channel.rate_mbps
    positions, velocities = np.zeros((n_ues, 2)), np.zeros((n_ues, 2))
    positions[k] = channel.x_m, channel.y_m
    velocities[k] = channel.vx_mps, channel.vy_mps
    hosts = np.full(n_ues, -1, dtype=np.int64)
    hosts[k] = channel.host_ap
    return Observation(step=step, time_s=time_s, sinr_db=sinr, capacity_mbps=cap,
                       rates_mbps=rates, association=hosts, positions=positions,
                       velocities=velocities)


def state_observation(state: NetworkState) -> Observation:
    """The ``oracle`` observation of a received snapshot (copies, as the engine's builder)."""
    return Observation(step=state.step, time_s=state.time_s, sinr_db=state.sinr_db.copy(),
                       capacity_mbps=state.capacity_mbps.copy(),
                       rates_mbps=state.rates_mbps.copy(),
                       association=state.association.copy(), positions=state.positions.copy(),
                       velocities=state.velocities.copy())


def ap_view(ap_states, n_ues: int):
    """``(hosts (N,), time_share (N,))`` as the APs report them (-1 / 0 where none does).

    A UE listed by two APs (which a correct run never shows) keeps the lower AP id.
    """
    hosts = np.full(n_ues, -1, dtype=np.int64)
    shares = np.zeros(n_ues)
    for ap_id in sorted(ap_states, reverse=True):
        msg = ap_states[ap_id]
        ues = np.asarray(msg.attached_ues, dtype=np.int64)
        hosts[ues] = ap_id
        shares[ues] = np.asarray(msg.time_share, dtype=float)
    return hosts, shares


def decode(msg_type, data, logger, *, n_ues=None, n_aps=None):
    """Deserialize and validate raw CDR ``data``; ``None`` (logged) when it is malformed."""
    try:
        if hasattr(msg_type, 'deserialize'):
            msg = msg_type.deserialize(data)
        else:  # an rclpy message class
            from rclpy.serialization import deserialize_message
            msg = deserialize_message(bytes(data), msg_type)
    except (CdrError, ValueError, TypeError) as exc:
        logger.warn(f'dropped a malformed {getattr(msg_type, "__msgtype__", msg_type)}: {exc}',
                    throttle_duration_sec=1.0)
        return None
    reason = check_message(msg, n_ues=n_ues, n_aps=n_aps)
    if reason:
        logger.warn(f'dropped a message: {reason}', throttle_duration_sec=1.0)
        return None
    return msg


#: Offsets in the CDR of every message that starts ``uint64 seq``, ``uint64 run_id``,
#: ``builtin_interfaces/Time stamp``, ``uint64 step``: 4 (encapsulation) + 8 + 8 + 8.
SEQ_OFFSET = 4
RUN_ID_OFFSET = 12
STEP_OFFSET = 28


def _raw_u64(data, offset: int) -> int:
    if len(data) < offset + 8:
        return -1
    return int.from_bytes(bytes(data[offset:offset + 8]), 'little')


def raw_step(data) -> int:
    """The ``step`` of serialized ``NetworkSnapshot`` / ``HostAssignment`` bytes (no decode).

    Lets a node keep only the snapshots it will decode; -1 for a message too short.
    """
    return _raw_u64(data, STEP_OFFSET)


def raw_run_id(data) -> int:
    """The ``run_id`` of serialized hlwnet_msgs bytes (-1 for a message too short)."""
    return _raw_u64(data, RUN_ID_OFFSET)


def raw_seq(data) -> int:
    """The ``seq`` of serialized hlwnet_msgs bytes (-1 for a message too short)."""
    return _raw_u64(data, SEQ_OFFSET)
