"""Tests of the mobility models and the speed draws (MODEL.md §5)."""

import math

import numpy as np
import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.mobility import (MOBILITY_MODELS, draw_speeds, make_mobility, speed_grid,
                                 validate_mean_speed)
from hlwnet_ros.mobility.random_walk import RandomWalk
from hlwnet_ros.mobility.speeds import draw_stationary_speeds
from hlwnet_ros.mobility.walls import reflect_into_room
from hlwnet_ros.scenario import Scenario

SC = Scenario()


def _model(name, n=50, seed=0, sc=SC, mean_speed=3.0, **kw):
    rng = np.random.default_rng(seed)
    if 'speeds_mps' not in kw and 'speed_range' not in kw:
        kw['speeds_mps'] = draw_speeds(mean_speed, n, rng)
    return make_mobility(name, sc, n, rng, **kw)


def _speeds_of(trace, dt):
    return np.linalg.norm(np.diff(trace, axis=0), axis=2) / dt


# --- speeds -------------------------------------------------------------------------
@pytest.mark.parametrize('v_mean', [1, 2, 3, 4, 5])
def test_speed_grid_is_tenth_steps_up_to_twice_the_mean(v_mean):
    grid = speed_grid(v_mean)
    np.testing.assert_allclose(grid, np.arange(1, 20 * v_mean + 1) * 0.1)


def test_speed_grid_non_integer_and_tiny_means():
    np.testing.assert_allclose(speed_grid(2.5), np.linspace(0.1, 5.0, 50))
    np.testing.assert_allclose(speed_grid(0.02), [0.02])


@pytest.mark.parametrize('v_mean', [1, 5])
def test_draw_speeds_uses_the_whole_grid_with_mean_v_plus_five_cm(v_mean):
    speeds = draw_speeds(v_mean, 40000, np.random.default_rng(1))
    grid = speed_grid(v_mean)
    assert np.isin(speeds, grid).all()
    assert np.unique(speeds).size == grid.size
    # The grid {0.1, ..., 2 v} has mean v + 0.05.
    assert abs(speeds.mean() - (v_mean + 0.05)) < 0.06


@pytest.mark.parametrize('bad', [0, 0.0, -1, 5.01, float('nan'), float('inf'), 'fast', True,
                                 None])
def test_bad_mean_speed_is_a_config_error_naming_the_flag(bad):
    with pytest.raises(ConfigError, match='--speed'):
        validate_mean_speed(bad)
    with pytest.raises(ConfigError):
        draw_speeds(bad, 3, np.random.default_rng(0))


def test_good_mean_speeds_pass():
    assert validate_mean_speed(5) == 5.0
    assert validate_mean_speed(0.1) == 0.1


def test_stationary_speed_law_has_density_one_over_v():
    speeds = draw_stationary_speeds((1.0, 10.0), 40000, np.random.default_rng(2))
    assert speeds.min() >= 1.0 and speeds.max() <= 10.0
    assert abs(speeds.mean() - 9.0 / math.log(10.0)) < 0.05
    assert abs(np.mean(speeds < math.sqrt(10.0)) - 0.5) < 0.02


# --- construction errors --------------------------------------------------------------
def test_unknown_model_lists_the_choices():
    with pytest.raises(ConfigError, match='rwp, gauss-markov, random-walk'):
        make_mobility('levy', SC, 3, np.random.default_rng(0), speeds_mps=[1, 1, 1])
    assert MOBILITY_MODELS == ('rwp', 'gauss-markov', 'random-walk')


@pytest.mark.parametrize('name', MOBILITY_MODELS)
@pytest.mark.parametrize('kwargs, pattern', [
    ({'speeds_mps': [1.0, 2.0]}, 'speeds_mps'),
    ({'speeds_mps': [1.0, -2.0, 1.0]}, 'speeds_mps'),
    ({'speeds_mps': [1.0, float('nan'), 1.0]}, 'speeds_mps'),
    ({'speeds_mps': ['fast', 1.0, 1.0]}, 'speeds_mps'),
    ({}, 'exactly one'),
    ({'speeds_mps': [1, 1, 1], 'speed_range': (0, 1)}, 'exactly one'),
    ({'speed_range': (3.0, 1.0)}, 'speed_range'),
    ({'speed_range': (-1.0, 1.0)}, 'speed_range'),
    ({'speed_range': 4.0}, 'speed_range'),
])
def test_bad_speeds_are_config_errors(name, kwargs, pattern):
    with pytest.raises(ConfigError, match=pattern):
        make_mobility(name, SC, 3, np.random.default_rng(0), **kwargs)


@pytest.mark.parametrize('n_ues', [0, -3, 2.5, 'ten'])
def test_bad_ue_count_is_a_config_error(n_ues):
    with pytest.raises(ConfigError, match='--ues'):
        make_mobility('rwp', SC, n_ues, np.random.default_rng(0), speed_range=(0, 1))


def test_per_leg_rwp_needs_a_speed_range():
    sc = SC.replace(rwp_speed='per-leg')
    with pytest.raises(ConfigError, match='per-leg'):
        make_mobility('rwp', sc, 2, np.random.default_rng(0), speeds_mps=[1.0, 1.0])


def test_random_walk_rejects_flights_shorter_than_a_step():
    sc = SC.replace(random_walk_flight_m=0.05)
    with pytest.raises(ConfigError, match='random_walk_flight_m'):
        make_mobility('random-walk', sc, 2, np.random.default_rng(0), speeds_mps=[1.0, 6.0])
    with pytest.raises(ConfigError, match='direction_law'):
        RandomWalk(SC, 2, np.random.default_rng(0), speeds_mps=[1, 1], direction_law='levy')


@pytest.mark.parametrize('dt', [0, -0.01, float('nan'), '0.01'])
def test_bad_step_is_a_config_error(dt):
    with pytest.raises(ConfigError, match='dt'):
        _model('rwp').step(dt)


@pytest.mark.parametrize('n_steps', [-1, 1.5])
def test_bad_trace_length_is_a_config_error(n_steps):
    with pytest.raises(ConfigError, match='n_steps'):
        _model('gauss-markov').trace(n_steps)


def test_rng_must_be_a_generator():
    with pytest.raises(TypeError, match='Generator'):
        make_mobility('rwp', SC, 2, 42, speeds_mps=[1.0, 1.0])


# --- shared behaviour -------------------------------------------------------------------
@pytest.mark.parametrize('name', MOBILITY_MODELS)
@pytest.mark.parametrize('seed', [0, 1, 2024])
def test_same_seed_same_trace_and_other_seed_another(name, seed):
    a = _model(name, seed=seed).trace(300)
    b = _model(name, seed=seed).trace(300)
    c = _model(name, seed=seed + 1).trace(300)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize('name', MOBILITY_MODELS)
def test_per_leg_and_range_speeds_are_deterministic(name):
    sc = SC.replace(rwp_speed='per-leg')
    a = _model(name, sc=sc, seed=5, speed_range=(0.0, 10.0)).trace(300)
    b = _model(name, sc=sc, seed=5, speed_range=(0.0, 10.0)).trace(300)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize('name', MOBILITY_MODELS)
@pytest.mark.parametrize('room, dt, speed_range', [
    ((10.0, 10.0), 0.01, (5.0, 10.0)),
    ((7.3, 2.9), 0.1, (10.0, 40.0)),    # steps longer than the room is wide
])
def test_ues_stay_in_the_room(name, room, dt, speed_range):
    sc = SC.replace(room_length_m=room[0], room_width_m=room[1], lifi_spacing_m=0.5,
                    wifi_x_m=room[0] / 2, wifi_y_m=room[1] / 2)  # its AP inside the room
    trace = _model(name, n=40, sc=sc, speed_range=speed_range).trace(500, dt)
    assert trace.min() >= 0.0
    assert (trace[..., 0] <= room[0]).all() and (trace[..., 1] <= room[1]).all()


@pytest.mark.parametrize('name', MOBILITY_MODELS)
def test_velocities_speeds_headings_match_the_last_displacement(name):
    model = _model(name, n=30)
    for _ in range(120):
        before = model.positions
        model.step()
        np.testing.assert_allclose(model.velocities, (model.positions - before) / SC.step_s)
    np.testing.assert_allclose(model.speeds, np.linalg.norm(model.velocities, axis=1))
    moving = model.speeds > 0
    np.testing.assert_allclose(np.cos(model.headings[moving]),
                               model.velocities[moving, 0] / model.speeds[moving])
    np.testing.assert_allclose(np.sin(model.headings[moving]),
                               model.velocities[moving, 1] / model.speeds[moving])


@pytest.mark.parametrize('name', MOBILITY_MODELS)
def test_initial_velocity_is_the_intended_one(name):
    speeds = np.linspace(0.5, 4.0, 20)
    model = _model(name, n=20, speeds_mps=speeds)
    np.testing.assert_allclose(model.speeds, speeds)
    assert model.velocities.shape == (20, 2) and model.positions.shape == (20, 2)
    assert model.headings.shape == (20,)


@pytest.mark.parametrize('name', MOBILITY_MODELS)
def test_arrays_are_read_only_snapshots(name):
    model = _model(name)
    pos = model.positions
    kept = pos.copy()
    with pytest.raises(ValueError):
        pos[0, 0] = 1.0
    model.step()
    np.testing.assert_array_equal(pos, kept)
    assert not np.array_equal(model.positions, kept)


@pytest.mark.parametrize('name', MOBILITY_MODELS)
def test_standing_ues_stay_and_keep_a_heading(name):
    # Without speed noise (Gauss-Markov would otherwise move a UE of mean speed 0).
    sc = SC.replace(gauss_markov_speed_std_mps=0.0)
    model = _model(name, n=3, sc=sc, speeds_mps=[0.0, 0.0, 1.0])
    start = model.positions
    for _ in range(50):
        model.step()
    np.testing.assert_array_equal(model.positions[:2], start[:2])
    assert np.isfinite(model.headings).all()
    np.testing.assert_array_equal(model.speeds[:2], 0.0)


@pytest.mark.parametrize('name', ['rwp', 'random-walk'])
@pytest.mark.parametrize('v_mean', [1, 5])
def test_constant_speed_models_keep_the_mean_speed(name, v_mean):
    model = _model(name, n=100, mean_speed=v_mean)
    nominal = model.speeds.copy()
    speeds = _speeds_of(model.trace(1000), SC.step_s)
    # Waypoint snaps and wall reflections only ever shorten a step.
    assert (speeds <= nominal * (1 + 1e-9) + 1e-12).all()
    np.testing.assert_allclose(speeds.mean(axis=0), nominal, rtol=0.03)


@pytest.mark.parametrize('v_mean', [2, 5])
def test_gauss_markov_mean_speed_is_the_drawn_one(v_mean):
    model = _model('gauss-markov', n=100, mean_speed=v_mean)
    nominal = model.speeds.copy()
    speeds = _speeds_of(model.trace(1000), SC.step_s)
    fast = nominal >= 3.0  # clipping at zero is negligible above 3 sigma
    assert abs(speeds[:, fast].mean() - nominal[fast].mean()) < 0.05 * nominal[fast].mean()
    # The latent AR(1) speed has stationary standard deviation sigma = 1 m/s.
    assert 0.8 < speeds[:, fast].std(axis=0).mean() < 1.2


def test_gauss_markov_without_noise_moves_straight_at_its_speed():
    sc = SC.replace(gauss_markov_speed_std_mps=0.0, gauss_markov_heading_std_rad=0.0)
    model = _model('gauss-markov', n=20, sc=sc, speeds_mps=np.full(20, 2.0))
    headings = [model.headings.copy()]
    speeds, velocities = [], []
    for _ in range(2000):
        model.step()
        headings.append(model.headings.copy())
        speeds.append(model.speeds.copy())
        velocities.append(model.velocities.copy())
    headings, speeds, velocities = np.array(headings), np.array(speeds), np.array(velocities)
    assert (speeds <= 2.0 + 1e-9).all()
    full = np.isclose(speeds, 2.0)
    assert np.mean(full) > 0.98
    # Mirroring only flips velocity components: |vx| and |vy| never change off the bounces.
    for ue in range(20):
        along = np.abs(velocities[full[:, ue], ue])
        np.testing.assert_allclose(along, np.broadcast_to(along[0], along.shape), atol=1e-9)
    # Between bounces a UE keeps its heading at 2 m/s; each bounce mirrors it off a wall
    # (two heading changes: into the shortened bounce step and out of it).
    turns = np.abs(np.angle(np.exp(1j * np.diff(headings, axis=0)))) > 1e-6
    assert 20 < turns.sum() < 20 * 2000 * 0.01


def test_reflection_mirrors_positions_and_flags_the_axis():
    bounds = np.array([10.0, 5.0])
    xy = np.array([[-1.0, 2.0], [12.0, 6.0], [3.0, 5.0], [25.0, -7.0], [4.0, 4.0]])
    folded, flipped = reflect_into_room(xy, bounds)
    np.testing.assert_allclose(folded, [[1.0, 2.0], [8.0, 4.0], [3.0, 5.0], [5.0, 3.0],
                                        [4.0, 4.0]])
    np.testing.assert_array_equal(flipped, [[True, False], [True, True], [False, False],
                                            [False, False], [False, False]])


# --- random waypoint ------------------------------------------------------------------
def _spread(xy):
    centre = np.array([SC.room_length_m, SC.room_width_m]) / 2
    return np.mean(np.sum((xy - centre) ** 2, axis=1))


# Stationary mean squared distance to the centre of a 10 m x 10 m room under RWP, m^2
# (Monte Carlo, 2e7 length-weighted legs). Uniform positions give 16.7; legs drawn without
# the length bias give 11.1.
RWP_STATIONARY_SPREAD_M2 = 10.67


def test_rwp_starts_in_its_stationary_distribution():
    big = _model('rwp', n=40000, seed=3, speeds_mps=np.full(40000, 5.0))
    assert abs(_spread(big.positions) - RWP_STATIONARY_SPREAD_M2) < 0.15
    n = 4000
    model = _model('rwp', n=n, seed=4, speeds_mps=np.full(n, 5.0))
    initial = _spread(model.positions)
    for _ in range(600):  # 30 s at 5 m/s: about 30 legs each
        model.step(0.05)
    later = _spread(model.positions)
    assert abs(initial - later) < 0.5
    assert abs(later - RWP_STATIONARY_SPREAD_M2) < 0.5


def test_rwp_snaps_onto_the_waypoint_and_draws_the_next():
    model = _model('rwp', n=50, speeds_mps=np.full(50, 5.0))
    arrivals = 0
    for _ in range(400):
        target = model.waypoints
        model.step()
        arrived = np.any(model.waypoints != target, axis=1)
        np.testing.assert_array_equal(model.positions[arrived], target[arrived])
        arrivals += arrived.sum()
    assert arrivals > 50


def test_rwp_per_leg_speeds_change_at_waypoints_only():
    sc = SC.replace(rwp_speed='per-leg')
    model = _model('rwp', n=200, sc=sc, speed_range=(0.0, 10.0))
    changed = 0
    for _ in range(300):
        target, speed = model.waypoints, model.nominal_speeds
        model.step()
        arrived = np.any(model.waypoints != target, axis=1)
        now = model.nominal_speeds
        np.testing.assert_array_equal(now[~arrived], speed[~arrived])
        changed += np.sum(now[arrived] != speed[arrived])
        assert (now > 0.0).all() and (now <= 10.0).all()
    assert changed > 20


def test_rwp_per_leg_initial_speeds_are_stationary():
    sc = SC.replace(rwp_speed='per-leg')
    model = _model('rwp', n=4000, sc=sc, seed=4, speed_range=(1.0, 10.0))
    start = model.nominal_speeds.mean()
    for _ in range(300):
        model.step(0.05)
    assert abs(start - 9.0 / math.log(10.0)) < 0.15
    assert abs(model.nominal_speeds.mean() - start) < 0.25


def test_rwp_constant_mode_with_a_range_keeps_each_speed():
    model = _model('rwp', n=30, speed_range=(1.0, 2.0))
    speeds = model.nominal_speeds
    assert (speeds > 1.0).all() and (speeds <= 2.0).all()
    for _ in range(500):
        model.step()
    np.testing.assert_array_equal(model.nominal_speeds, speeds)


# --- random walk ------------------------------------------------------------------------
def test_random_walk_turns_at_the_end_of_each_flight():
    sc = SC.replace(room_length_m=100.0, room_width_m=100.0, random_walk_flight_m=1.0)
    model = _model('random-walk', n=20, sc=sc, speeds_mps=np.full(20, 1.0))
    headings = [model.headings.copy()]
    trace = model.trace(0)
    for _ in range(350):
        model.step()
        headings.append(model.headings.copy())
        trace = np.concatenate((trace, model.positions[None]))
    # UEs that never came near a wall (3.5 m of path) turn only at flight ends.
    clear = np.all((trace.min(axis=0) > 0.1) & (trace.max(axis=0) < 99.9), axis=1)
    assert clear.sum() >= 10
    turned = np.abs(np.diff(np.array(headings)[:, clear], axis=0)) > 1e-9
    # A 1 m flight at 1 m/s is 100 steps; the first step already uses the first direction.
    assert (np.flatnonzero(turned.any(axis=1)) == [100, 200, 300]).all()
    assert turned[[100, 200, 300]].all()


@pytest.mark.parametrize('law, diagonal_share', [('uniform', 1 / 3),
                                                 ('pymobility', 1 - math.tan(math.pi / 6))])
def test_random_walk_direction_laws(law, diagonal_share):
    model = RandomWalk(SC, 20000, np.random.default_rng(6), speeds_mps=np.ones(20000),
                       direction_law=law)
    off_axis = np.abs(np.mod(model.headings, math.pi / 2) - math.pi / 4)
    assert abs(np.mean(off_axis < math.pi / 12) - diagonal_share) < 0.02
