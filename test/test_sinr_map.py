"""SINR map: grid, clipping, lookup, symmetry, disk cache, the channel API and the CLI."""

import argparse
import os

import numpy as np
import pytest

from hlwnet_ros.cli import channel as channel_cli
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.physics import sinr_map, wifi_channel
from hlwnet_ros.physics.capacity import capacity_mbps
from hlwnet_ros.physics.channel import make_channel
from hlwnet_ros.physics.sinr_model import SinrModel
from hlwnet_ros.scenario import PRESETS

#: A coarse grid keeps every build here well under a second.
COARSE = PRESETS['ji2024'].replace(channel_resolution_m=0.5)


@pytest.fixture(autouse=True)
def _fresh_memory():
    sinr_map.clear_memory_cache()
    yield
    sinr_map.clear_memory_cache()


@pytest.fixture(scope='module')
def coarse_map():
    return sinr_map.build(COARSE)


def test_map_shape_centres_and_clipping(coarse_map):
    assert coarse_map.shape == (20, 20, 17)
    np.testing.assert_allclose(coarse_map.x_centres[:2], [0.25, 0.75])
    assert coarse_map.resolution == 0.5
    assert coarse_map.sinr_db.min() >= COARSE.sinr_min_db
    assert coarse_map.sinr_db.max() <= COARSE.sinr_max_db
    assert coarse_map.physics_hash == COARSE.physics_hash()
    assert not coarse_map.sinr_db.flags.writeable


def test_map_values_are_the_model_at_the_centres(coarse_map):
    model = SinrModel(COARSE)
    xy = np.array([[coarse_map.x_centres[3], coarse_map.y_centres[11]]])
    np.testing.assert_allclose(coarse_map.sinr_db[3, 11], model.clipped_sinr_db(xy)[0],
                               atol=1e-9)


def test_lookup_is_nearest_cell_and_clamped(coarse_map):
    xy = np.array([[0.1, 0.1], [0.74, 9.9], [-5.0, 20.0], [4.99, 5.01]])
    got = coarse_map.lookup(xy)
    np.testing.assert_array_equal(got[0], coarse_map.sinr_db[0, 0])
    np.testing.assert_array_equal(got[1], coarse_map.sinr_db[1, 19])
    np.testing.assert_array_equal(got[2], coarse_map.sinr_db[0, 19])
    np.testing.assert_array_equal(got[3], coarse_map.sinr_db[9, 10])


def test_map_is_mirror_symmetric_without_wifi_fading():
    sc = COARSE.replace(wifi_fading='none')
    sinr = sinr_map.build(sc).sinr_db
    grid = np.arange(16).reshape(4, 4)
    perm_x = np.append(grid[:, ::-1].ravel(), 16)
    perm_y = np.append(grid[::-1, :].ravel(), 16)
    np.testing.assert_allclose(sinr[::-1, :, :][:, :, perm_x], sinr, atol=1e-9)
    np.testing.assert_allclose(sinr[:, ::-1, :][:, :, perm_y], sinr, atol=1e-9)


@pytest.mark.parametrize('seed', [1, 2024])
def test_build_is_deterministic(seed):
    sc = COARSE.replace(wifi_fading_seed=seed)
    a, b = sinr_map.build(sc), sinr_map.build(sc)
    np.testing.assert_array_equal(a.sinr_db, b.sinr_db)
    other = sinr_map.build(sc.replace(wifi_fading_seed=seed + 1)).sinr_db
    np.testing.assert_array_equal(other[..., :16], a.sinr_db[..., :16])  # LiFi unaffected
    assert not np.array_equal(other[..., 16], a.sinr_db[..., 16])


def test_load_or_build_writes_then_reads_the_cache(tmp_path):
    first = sinr_map.load_or_build(COARSE, str(tmp_path))
    path = sinr_map.cache_path(COARSE, str(tmp_path))
    assert os.path.isfile(path)
    assert [p.name for p in tmp_path.iterdir()] == [os.path.basename(path)]  # no temp left
    sinr_map.clear_memory_cache()
    again = sinr_map.load_or_build(COARSE, str(tmp_path))
    assert again is not first
    np.testing.assert_array_equal(again.sinr_db, first.sinr_db)
    assert again.physics_hash == COARSE.physics_hash()
    assert sinr_map.load_or_build(COARSE, str(tmp_path)) is again  # in-process memo


def test_cache_dir_defaults_to_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv('HLWNET_CACHE_DIR', str(tmp_path / 'cache'))
    assert sinr_map.default_cache_dir() == str(tmp_path / 'cache')
    sinr_map.load_or_build(COARSE)
    assert os.path.isfile(sinr_map.cache_path(COARSE))


@pytest.mark.parametrize('damage', ['garbage', 'truncated', 'wrong-hash'])
def test_a_damaged_cache_file_is_rebuilt(tmp_path, damage, coarse_map):
    path = sinr_map.cache_path(COARSE, str(tmp_path))
    if damage == 'garbage':
        with open(path, 'wb') as fh:
            fh.write(b'not an npz file')
    elif damage == 'truncated':
        coarse_map.save(path)
        with open(path, 'r+b') as fh:
            fh.truncate(os.path.getsize(path) // 2)
    else:
        other = sinr_map.build(COARSE.replace(wifi_fading_seed=7))
        other.save(path)
    rebuilt = sinr_map.load_or_build(COARSE, str(tmp_path))
    np.testing.assert_array_equal(rebuilt.sinr_db, coarse_map.sinr_db)
    sinr_map.clear_memory_cache()
    np.testing.assert_array_equal(sinr_map.SinrMap.load(path).sinr_db, coarse_map.sinr_db)


def test_different_physics_use_different_cache_files(tmp_path):
    a = sinr_map.cache_path(COARSE, str(tmp_path))
    b = sinr_map.cache_path(COARSE.replace(lifi_interference='full'), str(tmp_path))
    c = sinr_map.cache_path(COARSE.replace(step_s=0.001), str(tmp_path))  # not physics
    assert a != b and a == c


def test_exact_channel_equals_the_map_at_cell_centres(tmp_path, coarse_map):
    exact = make_channel(COARSE, mode='exact')
    mapped = make_channel(COARSE, cache_dir=str(tmp_path))
    assert exact.mode == 'exact' and exact.map is None
    assert mapped.mode == 'map' and mapped.map.shape == coarse_map.shape
    gx, gy = np.meshgrid(coarse_map.x_centres, coarse_map.y_centres, indexing='ij')
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    np.testing.assert_allclose(exact.sinr_db(xy), mapped.sinr_db(xy), atol=1e-9)


def test_exact_channel_between_centres_uses_the_cell_fading():
    sc = COARSE.replace(channel_mode='exact')
    ch = make_channel(sc)
    xy = np.array([[1.3, 2.2], [1.45, 2.45]])  # same 0.5 m cell, different positions
    s = ch.sinr_db(xy)
    assert s.shape == (2, 17)
    assert not np.allclose(s[0, :16], s[1, :16])
    h_cell = wifi_channel.fading_field(sc)[2, 4]
    ue = np.column_stack([xy, np.zeros(2)])
    expected = 10 * np.log10(wifi_channel.wifi_snr(sc, ue, np.full(2, h_cell)))
    np.testing.assert_allclose(s[:, 16], np.clip(expected, -20, 70))
    cap = ch.capacity_mbps(xy)
    assert cap.shape == (2, 17) and np.all(cap > 0)


@pytest.mark.parametrize('preset', sorted(PRESETS))
def test_one_lookup_gives_the_sinr_and_its_capacity(tmp_path, preset):
    sc = PRESETS[preset].replace(channel_resolution_m=0.5)
    xy = np.random.default_rng(7).uniform(-1.0, 11.0, (300, 2))  # some outside the room
    for mode in ('map', 'exact'):
        ch = make_channel(sc, cache_dir=str(tmp_path), mode=mode)
        sinr, cap = ch.sinr_and_capacity(xy)
        np.testing.assert_array_equal(sinr, ch.sinr_db(xy))
        np.testing.assert_array_equal(cap, capacity_mbps(sinr, sc))
        np.testing.assert_array_equal(cap, ch.capacity_mbps(xy))


def test_unknown_channel_mode_is_a_config_error():
    with pytest.raises(ConfigError, match='channel_mode'):
        make_channel(COARSE, mode='magic')


def _parser():
    parser = argparse.ArgumentParser(prog='hlwnet')
    channel_cli.add_parser(parser.add_subparsers(dest='command'))
    return parser


def test_cli_map_writes_npz_and_png(tmp_path, monkeypatch):
    monkeypatch.setenv('HLWNET_CACHE_DIR', str(tmp_path / 'cache'))
    out, png = tmp_path / 'map.npz', tmp_path / 'map.png'
    args = _parser().parse_args(['channel', 'map', '--scenario', 'ji2024', '--resolution',
                                 '0.5', '--set', 'lifi_interference=none', '--out', str(out),
                                 '--png', str(png)])
    assert args.func(args) == 0
    data = np.load(out)
    assert data['sinr_db'].shape == (20, 20, 17)
    np.testing.assert_allclose(data['x'][:2], [0.25, 0.75])
    np.testing.assert_allclose(data['y'][-1], 9.75)
    sc = COARSE.replace(lifi_interference='none')
    assert str(data['physics_hash']) == sc.physics_hash()
    np.testing.assert_allclose(data['sinr_db'], sinr_map.build(sc).sinr_db)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize('argv, message', [
    (['--resolution', '5', '--out', 'x.npz'], '--resolution'),
    (['--resolution', '0.5'], '--out'),
    (['--out', 'x.txt'], '.npz'),
    (['--set', 'lifi_grid=40', '--out', 'x.npz'], 'lifi_grid'),
    (['--scenario', 'nope', '--out', 'x.npz'], 'nope'),
])
def test_cli_map_rejects_bad_flags(argv, message):
    args = _parser().parse_args(['channel', 'map', *argv])
    with pytest.raises(ConfigError, match=message):
        args.func(args)
