"""Node clocks: wall time, or simulation time from ``/clock`` when ``use_sim_time`` is set.

As in ROS 2, sim time is 0 until the first ``/clock`` message arrives, follows the
last-received ``rosgraph_msgs/Clock`` and may jump backwards (a restarted simulator or a
bag replay). Times are integers in nanoseconds; :func:`to_msg` / :func:`from_msg` convert
to and from ``builtin_interfaces/Time``.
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


class Clock:
    """A node's clock (``now()`` in ns; ``now_msg()`` as ``builtin_interfaces/Time``).

    Args:
        time_type: the ``builtin_interfaces/Time`` class.
        source: a :class:`TimeSource` for sim time, or ``None`` for wall time.
    """

    def __init__(self, time_type, source=None):
        self._time_type = time_type
        self._source = source

    @property
    def uses_sim_time(self) -> bool:
        """Whether this clock follows ``/clock``."""
        return self._source is not None

    def now(self) -> int:
        """Current time, ns since the epoch (wall) or since the simulation start (sim)."""
        source = self._source
        if source is not None:
            if source.refresh is not None:
                source.refresh()
            return source.ns
        return time.time_ns()

    def now_msg(self):
        """:meth:`now` as a ``builtin_interfaces/Time``."""
        return to_msg(self.now(), self._time_type)

    def wall_msg(self):
        """Wall-clock time as a ``builtin_interfaces/Time`` (handover leg stamps)."""
        return to_msg(time.time_ns(), self._time_type)
