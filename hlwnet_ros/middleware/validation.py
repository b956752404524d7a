"""Checks a receiving node runs on graph messages before trusting them.

Every node-facing message carries the sizes needed to validate it (``n_aps``, ``n_ues``,
``n_attached``); :func:`check_message` verifies that the arrays have those sizes, that every
float is finite and that ids are in range, and returns the reason a message is bad (or
``None``). Pass it as a subscription's ``validate`` hook::

    node.create_subscription(ChannelState, '/ue_7/channel_state', cb, RELIABLE(10),
                             validate=message_validator(n_ues=50, n_aps=17))

It works on this package's message classes and on rclpy's generated ones alike.
"""

import math

import numpy as np

#: type name -> {array field: size expression}; a size is a product of ints and size fields.
SIZE_RULES = {
    'hlwnet_msgs/msg/ChannelState': {'sinr_db': ('n_aps',), 'capacity_mbps': ('n_aps',)},
    'hlwnet_msgs/msg/NetworkSnapshot': {
        'sinr_db': ('n_ues', 'n_aps'), 'capacity_mbps': ('n_ues', 'n_aps'),
        'rates_mbps': ('n_ues',), 'association': ('n_ues',), 'positions_m': (2, 'n_ues'),
        'velocities_mps': (2, 'n_ues')},
    'hlwnet_msgs/msg/StepThroughput': {'throughput_mbps': ('n_ues',),
                                       'association': ('n_ues',)},
    'hlwnet_msgs/msg/UeFeedback': {'sinr_db': ('n_aps',)},
    'hlwnet_msgs/msg/ApState': {'attached_ues': ('n_attached',), 'time_share': ('n_attached',)},
    'hlwnet_msgs/msg/Topology': {'ap_positions_m': (3, 'n_aps'), 'ap_types': ('n_aps',)},
    'hlwnet_msgs/msg/HostAssignment': {'hosts': ('n_ues',)},
}

#: fields holding a UE id / an AP id (-1 allowed where "no AP" is meaningful).
UE_ID_FIELDS = ('ue_id',)
AP_ID_FIELDS = ('ap_id', 'to_ap')
HOST_FIELDS = ('host_ap', 'previous_host_ap', 'from_ap', 'new_ap')
HOST_ARRAYS = ('association', 'hosts')
UE_ARRAYS = ('attached_ues',)


def message_type_name(msg) -> str:
    """``pkg/msg/Name`` of a message of either backend."""
    name = getattr(type(msg), '__msgtype__', None)
    if name:
        return name
    return f'{type(msg).__module__.split(".")[0]}/msg/{type(msg).__name__}'


class _Plan:
    """What to check in the messages of one class (worked out once, from the first one)."""

    def __init__(self, msg):
        fields = tuple(msg.get_fields_and_field_types())
        self.type_name = message_type_name(msg)
        self.dims = tuple(n for n in ('n_ues', 'n_aps') if n in fields)
        self.sizes = tuple(SIZE_RULES.get(self.type_name, {}).items())
        self.float_scalars = tuple(n for n in fields if isinstance(getattr(msg, n), float))
        self.float_arrays = tuple(n for n in fields if _is_float_array(getattr(msg, n)))
        self.ids = tuple((n, kind) for n in fields for kind, names in _ID_RULES if n in names)


def _is_float_array(value) -> bool:
    if isinstance(value, np.ndarray):
        return value.dtype.kind == 'f'
    return type(value).__name__ == 'array' and getattr(value, 'typecode', '') in 'fd'


_ID_RULES = (('ue', UE_ID_FIELDS), ('ap', AP_ID_FIELDS), ('host', HOST_FIELDS),
             ('hosts', HOST_ARRAYS), ('ues', UE_ARRAYS))
_PLANS = {}
"""Message class -> :class:`_Plan` (building the field lists per message cost more than the
checks themselves)."""


def _plan(msg) -> _Plan:
    plan = _PLANS.get(type(msg))
    if plan is None:
        plan = _PLANS[type(msg)] = _Plan(msg)
    return plan


def check_message(msg, *, n_ues=None, n_aps=None):
    """Why ``msg`` is malformed, or ``None`` when it passes.

    Args:
        msg: a received message.
        n_ues: the run's number of UEs, when known (then sizes and ids must agree with it).
        n_aps: the run's number of APs, when known.
    """
    plan = _plan(msg)
    for check in (_check_dims, _check_sizes, _check_finite, _check_ids):
        reason = check(msg, plan, n_ues, n_aps)
        if reason:
            return f'{plan.type_name}: {reason}'
    return None


def message_validator(n_ues=None, n_aps=None):
    """A ``validate`` hook bound to the run's sizes."""
    return lambda msg: check_message(msg, n_ues=n_ues, n_aps=n_aps)


def _check_dims(msg, plan, n_ues, n_aps):
    for name in plan.dims:
        want = n_ues if name == 'n_ues' else n_aps
        if want is not None and getattr(msg, name) != want:
            return f'{name} = {getattr(msg, name)}, expected {want}'
    return None


def _check_sizes(msg, plan, n_ues, n_aps):
    for name, dims in plan.sizes:
        want = math.prod(getattr(msg, d) if isinstance(d, str) else d for d in dims)
        got = len(getattr(msg, name))
        if got != want:
            return f'len({name}) = {got}, expected {" * ".join(map(str, dims))} = {want}'
    return None


def _check_finite(msg, plan, n_ues, n_aps):
    for name in plan.float_scalars:
        value = getattr(msg, name)
        if not math.isfinite(value):
            return f'{name} is {value}'
    for name in plan.float_arrays:
        arr = np.asarray(getattr(msg, name), dtype=float)
        if arr.size and not np.isfinite(arr.sum()):  # one pass; find the index only if bad
            finite = np.isfinite(arr)
            if not finite.all():
                return f'{name} holds a non-finite value at index {int(np.argmin(finite))}'
    return None


def _check_ids(msg, plan, n_ues, n_aps):
    for name, kind in plan.ids:
        value = getattr(msg, name)
        if kind == 'ue' and n_ues is not None and not 0 <= value < n_ues:
            return f'{name} = {value} is not a UE id in [0, {n_ues})'
        if kind == 'ap' and n_aps is not None and not 0 <= value < n_aps:
            return f'{name} = {value} is not an AP id in [0, {n_aps})'
        if kind == 'host' and n_aps is not None and not -1 <= value < n_aps:
            return f'{name} = {value} is not an AP id in [-1, {n_aps})'
        if kind == 'hosts' and n_aps is not None and len(value):
            arr = np.asarray(value)
            if arr.min() < -1 or arr.max() >= n_aps:
                return f'{name} holds an AP id outside [-1, {n_aps})'
        if kind == 'ues' and n_ues is not None and len(value):
            arr = np.asarray(value)
            if arr.min() < 0 or arr.max() >= n_ues:
                return f'{name} holds a UE id outside [0, {n_ues})'
    return None
