"""Quality-of-service profiles of the graph, as named constants.

The rules (docs "About QoS settings", ROS2_INTEROP.md section 2.1): everything the lockstep
barrier or the metrics depend on is reliable (channel state included); only ``/clock`` and
purely informational streams may be best-effort; static topology is transient-local so late
joiners and the recorder still get it. History depth is not part of QoS matching, so a deep
or keep-all reader still matches a ROS 2 keep-last(10) writer.
"""

from dataclasses import dataclass

from hlwnet_ros.errors import ConfigError

_RELIABILITY = ('reliable', 'best_effort')
_DURABILITY = ('volatile', 'transient_local')
_HISTORY = ('keep_last', 'keep_all')


@dataclass(frozen=True)
class QoS:
    """A QoS profile: the four policies that matter for matching and delivery."""

    reliability: str = 'reliable'
    """``'reliable'`` or ``'best_effort'``."""
    durability: str = 'volatile'
    """``'volatile'`` or ``'transient_local'`` (late joiners get the last ``depth`` samples)."""
    history: str = 'keep_last'
    """``'keep_last'`` (the newest ``depth`` samples) or ``'keep_all'``."""
    depth: int = 10
    """History depth for ``keep_last`` (ignored for ``keep_all``)."""

    def __post_init__(self):
        """Reject unknown policy values."""
        for name, allowed in (('reliability', _RELIABILITY), ('durability', _DURABILITY),
                              ('history', _HISTORY)):
            if getattr(self, name) not in allowed:
                raise ConfigError(f'QoS {name} must be one of {", ".join(allowed)}; '
                                  f'got {getattr(self, name)!r}')
        if self.history == 'keep_last' and not (isinstance(self.depth, int) and self.depth >= 1):
            raise ConfigError(f'QoS depth must be an integer >= 1; got {self.depth!r}')

    @property
    def reliable(self) -> bool:
        """Reliable delivery."""
        return self.reliability == 'reliable'

    @property
    def transient_local(self) -> bool:
        """Late-joiner delivery of the retained samples."""
        return self.durability == 'transient_local'

    @property
    def keep_all(self) -> bool:
        """Unbounded history."""
        return self.history == 'keep_all'

    def describe(self) -> str:
        """Short text, e.g. ``'reliable, volatile, keep_last(10)'``."""
        hist = 'keep_all' if self.keep_all else f'keep_last({self.depth})'
        return f'{self.reliability}, {self.durability}, {hist}'


def RELIABLE(depth: int = 10) -> QoS:  # noqa: N802 - reads as a named profile
    """Reliable, volatile, keep-last(``depth``): the ROS 2 default for ``depth=10``."""
    return QoS('reliable', 'volatile', 'keep_last', depth)


def BEST_EFFORT(depth: int = 1) -> QoS:  # noqa: N802 - reads as a named profile
    """Best-effort, volatile, keep-last(``depth``): purely informational streams only."""
    return QoS('best_effort', 'volatile', 'keep_last', depth)


RELIABLE_KEEP_ALL = QoS('reliable', 'volatile', 'keep_all', 1)
"""Reliable, keep-all: lockstep signalling, handovers, metrics, the recorder's readers."""

BEST_EFFORT_CLOCK = QoS('best_effort', 'volatile', 'keep_last', 1)
"""``/clock``: what rclpy's time source subscribes with and ``ros2 bag play --clock`` offers."""

TRANSIENT_LOCAL_TOPOLOGY = QoS('reliable', 'transient_local', 'keep_last', 1)
"""Static topology / configuration: the last sample reaches late joiners."""

SERVICES = QoS('reliable', 'volatile', 'keep_all', 1)
"""Service request and reply topics: reliable and volatile like ROS 2's services profile
(restarted servers get no stale requests), keep-all so a burst of 100 UE requests to one AP
is never overwritten."""


def as_qos(qos) -> QoS:
    """A :class:`QoS` from a profile or an int depth (rclpy accepts both)."""
    if isinstance(qos, QoS):
        return qos
    if isinstance(qos, int) and not isinstance(qos, bool):
        return RELIABLE(qos)
    raise ConfigError(f'QoS must be a QoS profile or an int depth, got {qos!r}')


def compatible(offered: QoS, requested: QoS) -> bool:
    """Whether a writer offering ``offered`` matches a reader requesting ``requested``.

    DDS request/offer rules: a reliable reader needs a reliable writer, a transient-local
    reader needs a transient-local writer; history never blocks a match.
    """
    if requested.reliable and not offered.reliable:
        return False
    return not (requested.transient_local and not offered.transient_local)
