"""The Foxglove layout in config/ (pure: its bag paths are checked in test_viz_graph.py)."""

from layout_paths import load, panels_in_tree, references


def test_layout_is_json_with_every_panel_configured():
    """Valid JSON; the split tree names exactly the configured panels; the asked-for panels."""
    layout = load()
    assert sorted(panels_in_tree(layout['layout'])) == sorted(layout['configById'])
    kinds = sorted(p.split('!')[0] for p in layout['configById'])
    assert kinds == ['3D', 'Plot', 'Plot', 'RawMessages']
    topics, paths, frames = references(layout)
    assert topics == {'/hlwnet/markers'} and frames == {'room'}
    assert paths == {'/hlwnet/throughput.network_throughput_mbps', '/hlwnet/satisfaction.data',
                     '/hlwnet/handover_events'}
