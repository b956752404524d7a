"""rosbag2's ``metadata.yaml`` (version 9, Jazzy) and the QoS profiles it lists.

``ros2 bag info/play`` read this file; rosbags needs it too. The same text is stored in
the MCAP file as the ``rosbag2`` metadata record (key ``serialized_metadata``), so a lost
``metadata.yaml`` can be regenerated from the MCAP file alone (:mod:`.recover`).
"""

import copy
import functools
from pathlib import Path

import yaml

from hlwnet_ros.errors import BagError

VERSION = 9
"""rosbag2 metadata version of Jazzy (bag_metadata.hpp)."""

ROS_DISTRO = 'jazzy'
"""The distribution whose message definitions the bag uses."""

METADATA_FILE = 'metadata.yaml'
TOP_KEY = 'rosbag2_bagfile_information'
MCAP_RECORD = 'rosbag2'
"""Name of the MCAP metadata record holding the serialized metadata (rosbag2's MCAP plugin)."""

INFINITE = {'sec': 9223372036, 'nsec': 854775807}
"""RMW_DURATION_INFINITE as rosbag2 writes it (deadline, lifespan, lease duration)."""


def qos_profile(qos) -> dict:
    """One offered-QoS entry of rosbag2 from a middleware :class:`~..qos.QoS`."""
    return {
        'history': 'keep_all' if qos.keep_all else 'keep_last',
        'depth': 0 if qos.keep_all else int(qos.depth),
        'reliability': qos.reliability,
        'durability': qos.durability,
        'deadline': dict(INFINITE),
        'lifespan': dict(INFINITE),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(INFINITE),
        'avoid_ros_namespace_conventions': False,
    }


def qos_from_profiles(profiles):
    """The middleware QoS of the first rosbag2 profile (reliable keep-last(10) if none)."""
    from hlwnet_ros.middleware.qos import QoS
    if not profiles:
        return QoS()
    prof = profiles[0]
    history = 'keep_all' if prof.get('history') == 'keep_all' else 'keep_last'
    reliability = 'best_effort' if prof.get('reliability') == 'best_effort' else 'reliable'
    durability = ('transient_local' if prof.get('durability') == 'transient_local'
                  else 'volatile')
    depth = int(prof.get('depth') or 0) or (1 if history == 'keep_all' else 10)
    return QoS(reliability, durability, history, depth)


def profiles_yaml(profiles) -> str:
    """The YAML text rosbag2 puts into an MCAP channel's ``offered_qos_profiles``."""
    return yaml.safe_dump(list(profiles), sort_keys=False).rstrip('\n')


def load_yaml(text):
    """``yaml.safe_load``, with libyaml where available.

    A bag's metadata.yaml is ~30 KB of nested mappings: 0.2 s in pure Python.
    """
    return yaml.load(text, Loader=getattr(yaml, 'CSafeLoader', yaml.SafeLoader))


def parse_profiles(text):
    """Profiles from a channel's ``offered_qos_profiles`` text ([] when absent or bad)."""
    return copy.deepcopy(_parse_profiles(text))


@functools.lru_cache(maxsize=64)
def _parse_profiles(text):
    # A bag has a handful of distinct profile texts over its 100+ channels: parse each once.
    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)  # libyaml when available
    try:
        value = yaml.load(text, Loader=loader) if text else []
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


def build(*, file_name, topics, counts, start_ns, end_ns, custom_data=None,
          compression=''):
    """The metadata document.

    Args:
        file_name: the MCAP file's name (relative to the bag folder).
        topics: ``[{'name', 'type', 'offered_qos_profiles', 'type_description_hash'}]``.
        counts: ``{topic: message count}``.
        start_ns: first log time, ns (0 for an empty bag).
        end_ns: last log time, ns.
        custom_data: ``{str: str}`` stored as rosbag2 ``custom_data``.
        compression: ``''`` (rosbag2 keeps MCAP chunk compression out of this file).
    """
    total = int(sum(counts.values()))
    duration = max(0, int(end_ns) - int(start_ns)) if total else 0
    start = int(start_ns) if total else 0
    entries = [{'topic_metadata': {
        'name': t['name'], 'type': t['type'], 'serialization_format': 'cdr',
        'offered_qos_profiles': list(t['offered_qos_profiles']),
        'type_description_hash': t['type_description_hash']},
        'message_count': int(counts.get(t['name'], 0))} for t in topics]
    return {TOP_KEY: {
        'version': VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': entries,
        'compression_format': compression,
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': total}],
        'custom_data': dict(custom_data or {}),
        'ros_distro': ROS_DISTRO,
    }}


def dump(document) -> str:
    """YAML text of a metadata document (rosbag2's key order)."""
    return yaml.safe_dump(document, sort_keys=False, width=120)


def write(folder, document) -> Path:
    """Write ``metadata.yaml`` into ``folder`` atomically (temp file, then rename)."""
    path = Path(folder) / METADATA_FILE
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(dump(document))
    tmp.replace(path)
    return path


def read(folder) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of a bag folder."""
    path = Path(folder) / METADATA_FILE
    try:
        doc = load_yaml(path.read_text(encoding='utf-8'))
        info = doc[TOP_KEY]
    except FileNotFoundError:
        raise BagError(f'{path} not found') from None
    except (yaml.YAMLError, UnicodeDecodeError, TypeError, KeyError) as exc:
        # the error's class only: its text may quote the file's (arbitrary) bytes
        raise BagError(f'{path} is not rosbag2 metadata ({type(exc).__name__})') from None
    if not isinstance(info, dict):
        raise BagError(f'{path} is not rosbag2 metadata ({TOP_KEY} is not a mapping)')
    return info
