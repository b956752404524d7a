"""Node clocks: wall time, or simulation time from ``/clock`` when ``use_sim_time`` is set.

As in ROS 2, sim time is 0 until the first ``/clock`` message arrives, follows the
last-received ``rosgraph_msgs/Clock`` and may jump backwards (a restarted simulator or a
bag replay). :class:`Clock` and :class:`Time` are the Cyclone backend's, under rclpy's
names and meaning (``now()`` is a ``Time``, ``.nanoseconds`` its int value);
:func:`now_ns`, :func:`wall_msg` and :func:`uses_sim_time` are the helpers node code calls
on either backend; :func:`to_msg` / :func:`from_msg` convert integer nanoseconds to and
from ``builtin_interfaces/Time``.
"""

import time

NS_PER_S = 1_000_000_000


def from_msg(stamp) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def to_msg(ns: int, time_type):
    """A ``builtin_interfaces/Time`` (class ``time_type``) holding ``ns`` nanoseconds."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return time_type(sec=sec, nanosec=nanosec)


class TimeSource:
    """The latest ``/clock`` value shared by every sim-time node of a process.

    ``refresh`` (set by a backend) pulls ``/clock`` samples that have arrived but not been
    delivered yet, so :meth:`Clock.now` is current even when ``/clock`` does not wake the
    spin loop.
    """

    def __init__(self, refresh=None):
        self.ns = 0
        self.received = False
        self.refresh = refresh

    def update(self, ns: int) -> None:
        """Record a ``/clock`` reading."""
        self.ns = int(ns)
        self.received = True


class Time:
    """A point in time as rclpy's ``rclpy.time.Time`` has it (the subset the nodes use).

    ``nanoseconds``, ``seconds_nanoseconds()``, ``to_msg()``, comparisons and ``-``.
    """

    __slots__ = ('nanoseconds', '_time_type')

    def __init__(self, nanoseconds: int, time_type):
        self.nanoseconds = int(nanoseconds)
        self._time_type = time_type

    def seconds_nanoseconds(self):
        """``(sec, nanosec)``, as rclpy's."""
        return divmod(self.nanoseconds, NS_PER_S)

    def to_msg(self):
        """A ``builtin_interfaces/Time``."""
        return to_msg(self.nanoseconds, self._time_type)

    def __eq__(self, other):
        return isinstance(other, Time) and other.nanoseconds == self.nanoseconds

    def __lt__(self, other):
        return self.nanoseconds < other.nanoseconds

    def __le__(self, other):
        return self.nanoseconds <= other.nanoseconds

    def __gt__(self, other):
        return self.nanoseconds > other.nanoseconds

    def __ge__(self, other):
        return self.nanoseconds >= other.nanoseconds

    def __hash__(self):
        return hash(self.nanoseconds)

    def __sub__(self, other):
        """Nanoseconds between two times (rclpy gives a ``Duration``; this is the int)."""
        return self.nanoseconds - other.nanoseconds

    def __repr__(self):
        return f'Time(nanoseconds={self.nanoseconds})'


class Clock:
    """A node's clock under rclpy's names: ``now()`` is a :class:`Time`.

    ``ros_time_is_active`` as on rclpy's ``ROSClock`` (true with ``use_sim_time``);
    :meth:`now_ns` (int ns) is what this backend's timers use.

    Args:
        time_type: the ``builtin_interfaces/Time`` class.
        source: a :class:`TimeSource` for sim time, or ``None`` for wall time.
    """

    def __init__(self, time_type, source=None):
        self._time_type = time_type
        self._source = source

    @property
    def ros_time_is_active(self) -> bool:
        """Whether this clock follows ``/clock`` (rclpy's name)."""
        return self._source is not None

    def now_ns(self) -> int:
        """Current time, ns since the epoch (wall) or since the simulation start (sim)."""
        source = self._source
        if source is not None:
            if source.refresh is not None:
                source.refresh()
            return source.ns
        return time.time_ns()

    def now(self) -> Time:
        """Current time as a :class:`Time` (rclpy's meaning)."""
        return Time(self.now_ns(), self._time_type)


def now_ns(node) -> int:
    """``node``'s clock time in integer nanoseconds, on either backend."""
    return node.get_clock().now().nanoseconds


_TIME_TYPES = {}
"""clock class -> its ``builtin_interfaces/Time`` class (see :func:`wall_msg`)."""


def wall_msg(node):
    """Wall-clock time as a ``builtin_interfaces/Time`` of ``node``'s backend.

    For stamps that must be wall time whatever the node's clock follows (the handover
    legs): rclpy's ``Clock(clock_type=SYSTEM_TIME).now().to_msg()``, on either backend.
    """
    clock = node.get_clock()
    time_type = _TIME_TYPES.get(type(clock))
    if time_type is None:
        time_type = _TIME_TYPES[type(clock)] = type(clock.now().to_msg())
    sec, nanosec = divmod(time.time_ns(), NS_PER_S)
    return time_type(sec=sec, nanosec=nanosec)


def uses_sim_time(node) -> bool:
    """Whether ``node``'s clock follows ``/clock`` (``use_sim_time``), on either backend."""
    return bool(node.get_clock().ros_time_is_active)
