"""Can this machine and this middleware hold the graph's processes? Asked before any starts.

Two limits (``hlwnet run --ues`` goes up to 500, one process per UE):

- **DDS participants**: one per process plus the orchestrator's probe; one ``ROS_DOMAIN_ID``
  holds :data:`~hlwnet_ros.middleware.ros_env.DOMAIN_PARTICIPANTS` (120) before their RTPS
  ports reach the next domain's, on Cyclone DDS as on Fast DDS (the same port formula), so
  :func:`~hlwnet_ros.middleware.ros_env.check_participants` is asked on both backends.
- **memory**: each node kind's peak RSS as measured on this project's host (the ``graph``
  section of ``summary.json``: ``rss_mb_by_kind``), summed, against ``MemAvailable``.

Either refusal is a :class:`~hlwnet_ros.errors.ConfigError` (exit 2) that suggests
``--compose``, which runs every node in one process.
"""

from hlwnet_ros.errors import ConfigError

#: Peak RSS per node process, MB, rounded up from lockstep runs on this project's host
#: (Cyclone: 6-20 UEs; rclpy: 6-20 UEs). A kind not listed counts as a UE agent.
RSS_MB = {
    'cyclonedds': {'room_sim': 140, 'metrics_recorder': 130, 'access_point': 60,
                   'ue_agent': 65},
    'rclpy': {'room_sim': 160, 'metrics_recorder': 160, 'access_point': 85, 'ue_agent': 95},
}
COMPOSED_KINDS = ('room_sim', 'metrics_recorder')
"""What a composed process is counted as: the simulator and the recorder together."""
MEMORY_HEADROOM = 0.8
"""Share of ``MemAvailable`` the graph may plan to use (the OS and the caller keep the rest)."""


def estimated_rss_mb(kinds, backend: str) -> float:
    """The summed peak RSS, MB, of processes of ``kinds`` (executable names) on ``backend``."""
    table = RSS_MB.get(backend, RSS_MB['rclpy'])
    total = 0.0
    for kind in kinds:
        if kind == 'hlwnet_compose':
            total += sum(table[k] for k in COMPOSED_KINDS)
        else:
            total += table.get(kind, table['ue_agent'])
    return total


def available_memory_mb():
    """``MemAvailable`` of ``/proc/meminfo``, MB (None where there is no such file)."""
    try:
        with open('/proc/meminfo', encoding='ascii') as fh:
            for line in fh:
                if line.startswith('MemAvailable:'):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_capacity(kinds, backend: str, memory_mb=None) -> None:
    """Refuse a graph of processes ``kinds`` that the middleware or the memory cannot hold.

    Args:
        kinds: the executable name of each planned process.
        backend: ``cyclonedds`` or ``rclpy``.
        memory_mb: memory available, MB (default :func:`available_memory_mb`).

    Raises:
        ConfigError: too many DDS participants for one domain id, or more memory than
            :data:`MEMORY_HEADROOM` of what is available; the message suggests --compose.
    """
    from hlwnet_ros.middleware.ros_env import check_participants
    kinds = list(kinds)
    check_participants(len(kinds) + 1)  # + the orchestrator's probe
    memory_mb = available_memory_mb() if memory_mb is None else memory_mb
    need = estimated_rss_mb(kinds, backend)
    if memory_mb is not None and need > MEMORY_HEADROOM * memory_mb:
        raise ConfigError(
            f'this graph needs about {need / 1024:.1f} GB for its {len(kinds)} processes '
            f'(measured peak RSS per node kind on {backend}), more than '
            f'{MEMORY_HEADROOM:.0%} of the {memory_mb / 1024:.1f} GB available: use '
            '--compose (every node in one process), or fewer UEs')
