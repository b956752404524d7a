"""MSNN numpy inference: folding parity with torch, features, model-file errors."""

import math

import numpy as np
import pytest

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning.model_files import MODELS_DIR, save_model
from hlwnet_ros.learning.msnn_features import (FEATURES, movement_angle, movement_angle_one,
                                               msnn_features)
from hlwnet_ros.learning.msnn_inference import AP_TYPES, MsnnModel, MsnnSet, model_name
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']


def _torch():
    torch = pytest.importorskip('torch')
    torch.set_num_threads(1)  # tiny tensors: extra threads only spin on a shared machine
    return torch


def _random_arrays(seed: int = 0, n_in: int = 3) -> dict:
    rng = np.random.default_rng(seed)
    return {'w1': rng.normal(size=(16, n_in)), 'b1': rng.normal(size=16),
            'w2': rng.normal(size=(4, 16)), 'b2': rng.normal(size=4),
            'w3': rng.normal(size=(1, 4)), 'b3': rng.normal(size=1)}


def _trained_like_torch(seed: int, batchnorm: bool = True):
    """A torch MSNN with non-trivial BatchNorm statistics (a few train-mode passes)."""
    torch = _torch()
    from hlwnet_ros.learning.msnn_torch import MsnnTorch
    torch.manual_seed(seed)
    net = MsnnTorch(3, batchnorm=batchnorm)
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.3 * torch.randn_like(p))
        net.train()
        for _ in range(20):
            net(torch.rand(64, 3))
    return net.eval()


def _meta(ap_type=1, criterion='paper', features=FEATURES):
    return {'kind': 'msnn', 'scenario_hash': SC.physics_hash(), 'criterion': criterion,
            'ap_type': ap_type, 'features': list(features)}


def _raw_features(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-5, 60, n), rng.uniform(0, math.pi, n),
                            rng.uniform(0, 10, n)])


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('batchnorm', [True, False])
def test_folded_numpy_matches_torch(seed, batchnorm):
    torch = _torch()
    from hlwnet_ros.learning.msnn_torch import FoldedMsnnTorch, fold_arrays
    net = _trained_like_torch(seed, batchnorm)
    lo, span = np.array([-5.0, 0.0, 0.0]), np.array([65.0, math.pi, 10.0])
    model = MsnnModel(fold_arrays(net, lo, span), _meta())
    x = _raw_features(257, seed)
    with torch.no_grad():
        ref = np.clip(2.0 * net(torch.as_tensor((x - lo) / span, dtype=torch.float32))
                      .double().numpy(), 0.01, 2.0)
    np.testing.assert_allclose(model.predict(x), ref, atol=2e-6)
    single = np.array([model.predict_one(*row) for row in x[:20]])
    np.testing.assert_allclose(single, model.predict(x[:20]), atol=1e-12)
    twin = FoldedMsnnTorch(fold_arrays(net, lo, span))
    with torch.no_grad():
        np.testing.assert_allclose(twin(torch.as_tensor(x, dtype=torch.float32)).numpy(),
                                   ref, atol=2e-6)


def test_numpy_kernel_matches_plain_numpy_forward():
    arrays = _random_arrays(5)
    x = _raw_features(50)
    h = np.maximum(x @ arrays['w1'].T + arrays['b1'], 0.0)
    g = np.maximum(h @ arrays['w2'].T + arrays['b2'], 0.0)
    ref = np.clip(2.0 / (1.0 + np.exp(-(g @ arrays['w3'][0] + arrays['b3'][0]))), 0.01, 2.0)
    np.testing.assert_allclose(MsnnModel(arrays, _meta()).predict(x), ref, rtol=1e-12)


def test_output_is_clipped_to_the_interval_range():
    arrays = {'w1': np.zeros((16, 3)), 'b1': np.zeros(16), 'w2': np.zeros((4, 16)),
              'b2': np.zeros(4), 'w3': np.zeros((1, 4)), 'b3': np.array([-50.0])}
    assert MsnnModel(arrays, _meta()).predict_one(10.0, 1.0, 1.0) == 0.01
    arrays['b3'] = np.array([50.0])
    assert MsnnModel(arrays, _meta()).predict_one(10.0, 1.0, 1.0) == 2.0


def test_two_input_ablation_model():
    model = MsnnModel(_random_arrays(1, n_in=2), _meta(features=('sinr_db', 'speed_mps')))
    assert model.predict(np.ones((3, 2))).shape == (3,)
    assert model.predict_one(1.0, 1.0) == pytest.approx(model.predict(np.ones((1, 2)))[0])
    with pytest.raises(ValueError):
        model.predict(np.ones((3, 3)))


# --- features ----------------------------------------------------------------------------
def test_movement_angle_cases():
    pos = np.zeros((5, 2))
    ap = np.array([[1.0, 0.0]] * 4 + [[0.0, 0.0]])
    vel = np.array([[2.0, 0.0], [-1.0, 0.0], [0.0, 3.0], [0.0, 0.0], [1.0, 0.0]])
    theta = movement_angle(pos, vel, ap)
    np.testing.assert_allclose(theta, [0.0, math.pi, math.pi / 2, math.pi / 2, math.pi / 2])
    # Left and right of the UE->AP line give the same (unsigned) angle.
    left = movement_angle(pos[:1], np.array([[1.0, 1.0]]), ap[:1])
    right = movement_angle(pos[:1], np.array([[1.0, -1.0]]), ap[:1])
    assert left[0] == pytest.approx(math.pi / 4) and right[0] == pytest.approx(math.pi / 4)


def test_scalar_angle_matches_the_vectorised_one():
    rng = np.random.default_rng(3)
    pos, vel, ap = (rng.uniform(-3, 3, (200, 2)) for _ in range(3))
    vel[:5] = 0.0
    ap[5:10] = pos[5:10]
    one = [movement_angle_one(*p, *v, *a) for p, v, a in zip(pos, vel, ap)]
    np.testing.assert_allclose(one, movement_angle(pos, vel, ap), atol=1e-12)


def test_msnn_features_use_the_given_host():
    sinr = np.arange(2 * 17, dtype=float).reshape(2, 17)
    ap_xy = np.zeros((17, 3))
    ap_xy[3, :2] = (4.0, 0.0)
    f = msnn_features(sinr, np.zeros((2, 2)), np.array([[3.0, 4.0], [1.0, 0.0]]),
                      np.array([3, 16]), ap_xy)
    assert f[:, 0].tolist() == [3.0, 33.0]
    assert f[:, 2].tolist() == [5.0, 1.0]
    assert f[0, 1] == pytest.approx(math.acos(0.6))
    assert f[1, 1] == pytest.approx(math.pi / 2)  # right on top of its AP: undefined


# --- model files -------------------------------------------------------------------------
def _save_set(folder, criterion='paper', overrides=None):
    arrays = _random_arrays(0)
    for t in AP_TYPES:
        meta = _meta(t, criterion)
        meta.update((overrides or {}).get(t, {}))
        save_model(folder / f'{model_name(criterion, t)}.npz', arrays, meta)
    return arrays


def test_set_loads_and_routes_by_type(tmp_path):
    _save_set(tmp_path)
    models = MsnnSet.load('paper', tmp_path, SC)
    x = _raw_features(8)
    types = np.array([1, 2, 3, 4, 4, 3, 2, 1])
    out = models.predict(types, x)
    assert out.shape == (8,) and np.all((out >= 0.01) & (out <= 2.0))
    assert models.predict_one(2, *x[1]) == pytest.approx(out[1])
    with pytest.raises(ValueError, match='AP type 7'):
        models.predict_one(7, *x[0])


def test_missing_model_file_names_the_file(tmp_path):
    with pytest.raises(ModelFileError, match='msnn_paper_type1.npz'):
        MsnnSet.load('paper', tmp_path)


def test_corrupt_model_file_names_the_file(tmp_path):
    _save_set(tmp_path)
    bad = tmp_path / 'msnn_paper_type3.npz'
    bad.write_bytes(b'not a zip file at all')
    with pytest.raises(ModelFileError, match='msnn_paper_type3.npz'):
        MsnnSet.load('paper', tmp_path)


@pytest.mark.parametrize('override, message', [
    ({'kind': 'atcnn'}, 'expected .msnn.'),
    ({'scenario_hash': 'deadbeef'}, 'scenario hash'),
    ({'ap_type': 1}, 'type 1, expected .paper. type 2'),
    ({'criterion': 'ji2024'}, "criterion 'ji2024'"),
    ({'features': ['sinr_db', 'theta_rad', 'speed_mps'][::-1]}, 'takes inputs'),
])
def test_mismatched_model_file_names_the_file(tmp_path, override, message):
    _save_set(tmp_path, overrides={2: override})
    with pytest.raises(ModelFileError, match=message) as err:
        MsnnSet.load('paper', tmp_path, SC)
    assert 'msnn_paper_type2.npz' in str(err.value)


def test_wrong_layer_shapes_name_the_file(tmp_path):
    arrays = _random_arrays(0)
    arrays['w2'] = arrays['w2'][:, :8]
    path = save_model(tmp_path / 'odd.npz', arrays, _meta())
    with pytest.raises(ModelFileError, match='odd.npz'):
        MsnnModel.load(path)
    del arrays['b3']
    path = save_model(tmp_path / 'short.npz', arrays, _meta())
    with pytest.raises(ModelFileError, match='short.npz.*b3'):
        MsnnModel.load(path)


@pytest.mark.parametrize('criterion', ['paper', 'ji2024'])
def test_shipped_models_load_for_ji2024(criterion):
    models = MsnnSet.load(criterion, MODELS_DIR, SC)
    x = _raw_features(100)
    for t in AP_TYPES:
        out = models.predict(np.full(100, t), x)
        assert np.all((out >= 0.01) & (out <= 2.0))
        assert np.ptp(out) > 0.0  # the shipped models respond to their inputs


def test_bench_rows_have_the_documented_names():
    from hlwnet_ros.bench import msnn as bench_msnn
    model = MsnnModel(_random_arrays(2), _meta())
    rows = bench_msnn._numpy_rows(model, quick=True)
    assert [r['name'] for r in rows] == ['msnn-single', 'msnn-batched']
    assert [r['ues'] for r in rows] == [1, 100]
    batched = rows[1]
    assert batched['median_us'] == pytest.approx(batched['total_us'] / 100)
    assert all(r['min_us'] <= r['median_us'] <= r['max_us'] for r in rows)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_plain_float_interval_equals_the_kernel(seed):
    """``interval_s`` (no numba call, ms-atcnn in the engine) gives ``predict_one``'s value."""
    model = MsnnModel(_random_arrays(seed), _meta())
    x = _raw_features(300, seed)
    got = np.array([model.interval_s(*row) for row in x])
    np.testing.assert_allclose(got, [model.predict_one(*row) for row in x], rtol=1e-12)
    assert all(type(model.interval_s(*row)) is float for row in x[:3])


def test_plain_float_interval_clips_and_checks_its_inputs():
    arrays = {'w1': np.zeros((16, 3)), 'b1': np.zeros(16), 'w2': np.zeros((4, 16)),
              'b2': np.zeros(4), 'w3': np.zeros((1, 4)), 'b3': np.array([-800.0])}
    assert MsnnModel(arrays, _meta()).interval_s(10.0, 1.0, 1.0) == 0.01  # exp overflows
    arrays['b3'] = np.array([50.0])
    assert MsnnModel(arrays, _meta()).interval_s(10.0, 1.0, 1.0) == 2.0
    two = MsnnModel(_random_arrays(1, n_in=2), _meta(features=('sinr_db', 'speed_mps')))
    assert two.interval_s(1.0, 1.0) == pytest.approx(two.predict_one(1.0, 1.0), rel=1e-12)
    with pytest.raises(ValueError, match='expected 2 features'):
        two.interval_s(1.0, 1.0, 1.0)


def test_set_plain_float_interval_routes_by_type(tmp_path):
    _save_set(tmp_path)
    models = MsnnSet.load('paper', tmp_path, SC)
    x = _raw_features(4)
    for t, row in zip(AP_TYPES, x):
        assert models.interval_s(t, *row) == pytest.approx(models.predict_one(t, *row),
                                                           rel=1e-12)
    with pytest.raises(ValueError, match='AP type 7'):
        models.interval_s(7, *x[0])
