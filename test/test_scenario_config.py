"""Scenario dataclass: presets, YAML loading, overrides and validation."""

import dataclasses

import pytest
import yaml
from hypothesis import given, settings, strategies as st

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.scenario import PRESETS, Scenario, allowed_values, field_docs, load_scenario


def test_every_field_has_a_docstring():
    docs = field_docs()
    missing = [f.name for f in dataclasses.fields(Scenario) if not docs.get(f.name)]
    assert missing == []


def test_presets_differ_only_where_documented():
    ji, paper = PRESETS['ji2024'], PRESETS['paper']
    diff = {f.name for f in dataclasses.fields(Scenario)
            if getattr(ji, f.name) != getattr(paper, f.name)}
    assert diff == {'name', 'lifi_capacity', 'lifi_interference'}
    assert ji.physics_hash() != paper.physics_hash()


def test_ji2024_layout_counts():
    sc = PRESETS['ji2024']
    assert (sc.n_lifi, sc.n_aps, sc.wifi_index) == (16, 17, 16)


def test_physics_hash_ignores_non_physics_fields():
    sc = PRESETS['ji2024']
    assert sc.replace(gt_candidates=17).physics_hash() == sc.physics_hash()
    assert sc.replace(pd_fov_deg=70.0).physics_hash() != sc.physics_hash()


def test_yaml_file_with_base_and_overrides(tmp_path):
    path = tmp_path / 'mine.yaml'
    path.write_text(yaml.safe_dump({'base': 'paper', 'wall_reflectivity': 0.5, 'lifi_grid': 4}))
    sc = load_scenario(str(path), ['gt_candidates=3'])
    assert sc.name == 'mine'
    assert sc.lifi_capacity == 'paper'
    assert sc.wall_reflectivity == 0.5
    assert sc.gt_candidates == 3


@pytest.mark.parametrize('text, needle', [
    ('wall_reflectivity: [1, 2', 'is not valid YAML at line 1'),
    ('- just\n- a list\n', 'must hold a mapping'),
    ('no_such_field: 1\n', 'no_such_field'),
    ('base: nowhere\n', 'unknown base preset'),
    ('pd_fov_deg: 120\n', 'pd_fov_deg'),
    ('lifi_interference: sometimes\n', 'lifi_interference'),
    ('lifi_grid: 2.5\n', 'lifi_grid'),
])
def test_malformed_yaml_names_the_problem(tmp_path, text, needle):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=needle):
        load_scenario(str(path))


@pytest.mark.parametrize('item, needle', [
    ('pd_fov_deg=95', r'pd_fov_deg = 95.0 is out of range \(0.0, 90.0\)'),
    ('wall_reflectivity=-0.1', 'wall_reflectivity'),
    ('nonsense=1', 'unknown scenario field'),
    ('novalue', 'field=value'),
    ('sinr_min_db=80', 'sinr_min_db'),
    ('lifi_nlos=maybe', 'lifi_nlos must be true or false'),
    ('step_s=fast', r"step_s must be a number, got 'fast' \(allowed: \[0.001, 0.1\]\)"),
    ('lifi_grid=2.5', r'lifi_grid must be an integer, got 2.5 \(allowed: \[1, 10\]\)'),
])
def test_bad_overrides_name_the_field(item, needle):
    with pytest.raises(ConfigError, match=needle):
        load_scenario('ji2024', [item])


def test_integer_values_of_float_fields_hash_like_floats(tmp_path):
    path = tmp_path / 'ints.yaml'
    path.write_text('pd_fov_deg: 70\n')
    from_file = load_scenario(str(path))
    from_set = load_scenario('ji2024', ['pd_fov_deg=70'])
    assert from_file.pd_fov_deg == from_set.pd_fov_deg == 70.0
    assert isinstance(from_set.pd_fov_deg, float)
    assert from_file.physics_hash() == from_set.physics_hash() == \
        PRESETS['ji2024'].replace(pd_fov_deg=70.0).physics_hash()


def test_unknown_preset():
    with pytest.raises(ConfigError, match='unknown scenario'):
        load_scenario('ji2025')


def test_allowed_values_text():
    assert allowed_values('los_cutoff') == 'fov | semi-angle'
    assert allowed_values('pd_fov_deg') == '(0.0, 90.0)'
    assert allowed_values('lifi_nlos') == 'true | false'


_numeric = [f for f in dataclasses.fields(Scenario)
            if 'range' in f.metadata and f.type in (float, 'float')]


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(_numeric), st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_override_is_accepted_iff_in_range(f, value):
    lo, hi, lo_open, hi_open = f.metadata['range']
    try:
        sc = load_scenario('ji2024', {f.name: value})
    except ConfigError as exc:
        assert f.name in str(exc)
        return
    got = getattr(sc, f.name)
    assert lo <= got <= hi
    assert not (lo_open and got == lo) and not (hi_open and got == hi)


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=30))
def test_arbitrary_override_text_never_crashes(text):
    try:
        load_scenario('ji2024', [f'wall_reflectivity={text}'])
    except ConfigError as exc:
        assert 'wall_reflectivity' in str(exc)
