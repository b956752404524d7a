"""What the Foxglove layout in config/ refers to: panels, topics, message paths, frames."""

import json
from pathlib import Path

LAYOUT = Path(__file__).resolve().parent.parent / 'config' / 'foxglove_layout.json'


def load():
    """The layout as a dict."""
    return json.loads(LAYOUT.read_text())


def panels_in_tree(node):
    """Panel ids named in the ``layout`` tree (a string leaf or a split node)."""
    if isinstance(node, str):
        return [node]
    return panels_in_tree(node['first']) + panels_in_tree(node['second'])


def references(layout):
    """``(topics, message paths, fixed frames)`` the panels name."""
    topics, paths, frames = set(), set(), set()
    for panel_id, config in layout['configById'].items():
        kind = panel_id.split('!')[0]
        if kind == '3D':
            topics.update(t for t, v in config.get('topics', {}).items() if v.get('visible'))
            frames.add(config['followTf'])
        elif kind == 'Plot':
            paths.update(p['value'] for p in config['paths'])
        elif kind == 'RawMessages':
            paths.add(config['topicPath'])
    return topics, paths, frames


def resolve(path, bag_topics, first_message):
    """The value at ``/topic.field.sub`` in the topic's first message (KeyError if none).

    Args:
        path: a Foxglove message path without filters or slices.
        bag_topics: the bag's topic names.
        first_message: ``topic -> decoded message``.
    """
    topic = max((t for t in bag_topics if path == t or path.startswith(t + '.')), key=len)
    value = first_message(topic)
    for field in filter(None, path[len(topic):].split('.')):
        if field not in value.get_fields_and_field_types():
            raise KeyError(f'{path}: {type(value).__name__} has no field {field!r}')
        value = getattr(value, field)
    return value
