"""``hlwnet bag info``: what a bag holds, in the layout of ``ros2 bag info``.

Also compares the per-topic message counts with the run's ``summary.json`` (written by the
recorder beside the bag, key ``messages_by_topic``): the issue asks that they are equal.
"""

import json
import time

from hlwnet_ros.bags import layout
from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.errors import BagError


def bag_info(path, verify=False) -> dict:
    """Facts about the bag at ``path`` (folder or ``.mcap``) as a JSON-safe dict.

    Args:
        path: the bag folder or its ``.mcap`` file.
        verify: also decompress every chunk and check its CRC, and read every message.

    Raises:
        CorruptBagError: a CRC does not match (the damaged chunk is named).
    """
    with BagReader(path) as bag:
        integrity_check = bag.integrity
        if verify:
            integrity_check = verify_bag(bag)
        summary = bag.summary
        topics = bag.topics()
        compressions = sorted({c.compression or 'none' for c in summary.chunk_indexes})
        info = {
            'path': str(bag.folder),
            'files': [bag.mcap_path.name],
            'size_bytes': bag.mcap_path.stat().st_size,
            'storage_id': 'mcap',
            'profile': bag.header.profile,
            'library': bag.header.library,
            'start_ns': bag.start_ns,
            'end_ns': bag.end_ns,
            'duration_ns': max(0, bag.end_ns - bag.start_ns) if bag.message_count else 0,
            'messages': bag.message_count,
            'chunks': len(summary.chunk_indexes),
            'compression': compressions,
            'topics': [{'name': t.name, 'type': t.type, 'count': t.count,
                        'serialization_format': 'cdr'} for t in topics],
            'integrity': integrity_check.describe(),
            'verified': bool(verify),
        }
    info['metadata_problem'] = metadata_problem(info['path'], info['files'][0])
    stored = layout.summary_path(info['path'])
    info['summary_file'] = str(stored) if stored else None
    info['summary_count_differences'] = (count_differences(info, stored) if stored
                                         else None)
    return info


def metadata_problem(folder, mcap_name):
    """Why ``metadata.yaml`` does not describe the bag's MCAP file, or None."""
    from hlwnet_ros.bags import metadata
    try:
        listed = metadata.read(folder).get('relative_file_paths')
    except BagError as exc:
        return 'unreadable' if 'not found' not in str(exc) else 'missing'
    if listed != [mcap_name]:
        return f'lists {listed!r}, not {mcap_name}'
    return None


def verify_bag(bag):
    """Every chunk's CRC, then every message read back against the summary's counts.

    Raises:
        CorruptBagError: a chunk's CRC fails, or the messages read differ from the counts.
    """
    from hlwnet_ros.bags import integrity
    from hlwnet_ros.bags.reader import corrupt_error
    check = integrity.find_damage(bag.mcap_path, every_chunk=True)
    if check.damage:
        raise corrupt_error(bag.mcap_path, bag.folder, check.damage)
    read = {}
    for topic, _, _, _ in bag.raw_messages(order='file'):
        read[topic] = read.get(topic, 0) + 1
    counted = {t.name: t.count for t in bag.topics() if t.count}
    if read != counted:
        raise corrupt_error(bag.mcap_path, bag.folder, [integrity.Damage(
            'message index', f'{sum(read.values())} messages read, the summary counts '
                             f'{sum(counted.values())}')])
    return check


def count_differences(info, summary_path):
    """``['/topic: bag N, summary M', ...]`` where the bag and ``summary.json`` disagree."""
    try:
        doc = json.loads(summary_path.read_text())
    except (OSError, ValueError) as exc:
        raise BagError(f'cannot read {summary_path}: {exc}') from None
    recorded = doc.get('messages_by_topic')
    if not isinstance(recorded, dict):
        return ['summary.json has no messages_by_topic']
    in_bag = {t['name']: t['count'] for t in info['topics']}
    diffs = []
    for topic in sorted(set(in_bag) | set(recorded)):
        bag_n, sum_n = in_bag.get(topic, 0), recorded.get(topic, 0)
        if bag_n != sum_n:
            diffs.append(f'{topic}: bag {bag_n}, summary {sum_n}')
    if 'messages' in doc and doc['messages'] != info['messages']:
        diffs.append(f'total: bag {info["messages"]}, summary {doc["messages"]}')
    return diffs


def _stamp(ns):
    sec, frac = divmod(int(ns), 1_000_000_000)
    when = time.strftime('%b %e %Y %H:%M:%S', time.gmtime(sec))
    return f'{when}.{frac:09d} ({sec}.{frac:09d})'


def _size(n):
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024
    return f'{n} B'


def format_info(info) -> str:
    """Human-readable text of :func:`bag_info` (``ros2 bag info`` layout)."""
    dur = info['duration_ns']
    lines = [
        f'Files:             {", ".join(info["files"])}',
        f'Bag size:          {_size(info["size_bytes"])}',
        f'Storage id:        {info["storage_id"]} (profile {info["profile"]}, '
        f'{info["chunks"]} chunks, compression {"/".join(info["compression"]) or "none"})',
        f'Duration:          {dur // 1_000_000_000}.{dur % 1_000_000_000:09d}s',
        f'Start:             {_stamp(info["start_ns"])}',
        f'End:               {_stamp(info["end_ns"])}',
        f'Messages:          {info["messages"]}',
        f'Integrity:         {"verified: " if info.get("verified") else ""}'
        f'{info.get("integrity", "not checked")}',
    ]
    width = max((len(t['name']) for t in info['topics']), default=0)
    tw = max((len(t['type']) for t in info['topics']), default=0)
    for i, t in enumerate(info['topics']):
        head = 'Topic information: ' if i == 0 else ' ' * 19
        lines.append(f'{head}Topic: {t["name"]:<{width}} | Type: {t["type"]:<{tw}} | '
                     f'Count: {t["count"]} | Serialization Format: cdr')
    lines.append(f'Topics:            {len(info["topics"])}')
    if info.get('metadata_problem'):
        lines.append(f'metadata.yaml:     {info["metadata_problem"]} (the MCAP file was read; '
                     f'`hlwnet bag recover` rebuilds it)')
    diffs = info.get('summary_count_differences')
    if info.get('summary_file') is None:
        lines.append('summary.json:      none beside the bag')
    elif diffs:
        lines.append('summary.json:      counts DIFFER')
        lines.extend(f'                   {d}' for d in diffs)
    else:
        lines.append('summary.json:      message counts match')
    return '\n'.join(lines)
