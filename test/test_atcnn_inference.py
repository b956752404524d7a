"""Numpy ATCNN inference: parity with torch, structured == dense, the policy, no torch."""

import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip('torch')

from hlwnet_ros.learning.atcnn_inference import AtcnnModel  # noqa: E402
from hlwnet_ros.learning.atcnn_torch import AtcnnNet, export_arrays, torch_probabilities  # noqa
from hlwnet_ros.learning.mirror import mirror_all  # noqa: E402

TOL = 1e-5


def _random_arrays(seed):
    """Exported weights of a random net with non-trivial BatchNorm statistics."""
    torch.manual_seed(seed)
    net = AtcnnNet()
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    return export_arrays(net)


def _snapshot(n, seed):
    rng = np.random.default_rng(seed)
    sinr = rng.uniform(-20, 70, (n, 17))
    sinr[rng.random((n, 17)) < 0.4] = -20.0  # clipped links: exact zeros after normalising
    return sinr, rng.uniform(10, 500, n)


@pytest.fixture(scope='module', params=[0, 1])
def arrays(request):
    return _random_arrays(request.param)


@pytest.mark.parametrize('n', [2, 3, 17, 64, 100])
def test_numpy_paths_match_torch_eval(arrays, n):
    model = AtcnnModel(arrays, {'kind': 'atcnn'})
    sinr, rates = _snapshot(n, seed=n)
    x = mirror_all(sinr, rates)
    reference = torch_probabilities(arrays, x)
    np.testing.assert_allclose(model.dense_probabilities(x), reference, atol=TOL)
    np.testing.assert_allclose(model.probabilities_all(sinr, rates), reference, atol=TOL)
    for t in sorted({0, n // 2, n - 1}):
        np.testing.assert_allclose(model.probabilities_one(sinr, rates, t), reference[t],
                                   atol=TOL)
        np.testing.assert_allclose(model.dense_probabilities_one(sinr, rates, t), reference[t],
                                   atol=TOL)


def test_structured_equals_dense_and_decisions_are_argmax(arrays):
    model = AtcnnModel(arrays, {'kind': 'atcnn'})
    for n in (5, 40, 99):
        sinr, rates = _snapshot(n, seed=100 + n)
        probs = model.probabilities_all(sinr, rates)
        np.testing.assert_allclose(probs, model.dense_probabilities(mirror_all(sinr, rates)),
                                   atol=TOL)
        np.testing.assert_allclose(probs.sum(axis=1), 1.0, atol=1e-5)
        hosts = model.decide_all(sinr, rates)
        assert hosts.shape == (n,) and np.array_equal(hosts, probs.argmax(axis=1))
        assert model.decide_one(sinr, rates, n - 1) == int(probs[n - 1].argmax())


def test_cached_folding_is_reused_across_ue_counts(arrays):
    model = AtcnnModel(arrays, {'kind': 'atcnn'})
    sinr, rates = _snapshot(30, seed=3)
    first = model.probabilities_all(sinr, rates)
    model.probabilities_all(*_snapshot(31, seed=4))
    np.testing.assert_array_equal(model.probabilities_all(sinr, rates), first)


def test_bad_shapes_and_counts_raise(arrays):
    from hlwnet_ros.errors import ConfigError
    model = AtcnnModel(arrays, {'kind': 'atcnn'})
    with pytest.raises(ValueError, match='sinr_db'):
        model.decide_all(np.zeros((5, 16)), np.ones(5))
    with pytest.raises(ConfigError, match='ues'):
        model.decide_all(np.zeros((101, 17)), np.ones(101))
    with pytest.raises(IndexError):
        model.decide_one(*_snapshot(5, 0), target=5)


def test_policy_uses_the_batched_and_single_paths_alike(arrays, tmp_path):
    from hlwnet_ros.learning.model_files import save_model
    from hlwnet_ros.policies.atcnn import AtcnnPolicy
    from hlwnet_ros.policies.base import Observation, PolicyContext
    from hlwnet_ros.scenario import load_scenario
    sc = load_scenario('ji2024')
    path = save_model(tmp_path / 'm.npz', arrays, {'kind': 'atcnn',
                                                   'scenario_hash': sc.physics_hash()})
    n = 40
    sinr, rates = _snapshot(n, seed=9)
    policy = AtcnnPolicy(PolicyContext(sc, n, np.random.default_rng(0),
                                       options={'atcnn_model': str(path)}))
    obs = Observation(0, 0.0, sinr, np.ones_like(sinr), rates, np.zeros(n, int),
                      np.zeros((n, 2)), np.zeros((n, 2)))
    all_hosts = policy.decide(obs, np.arange(n)).hosts
    assert np.array_equal(all_hosts, AtcnnModel(arrays, {}).decide_all(sinr, rates))
    assert np.array_equal(policy.decide(obs, np.array([3, 17])).hosts, all_hosts[[3, 17]])
    assert policy.schedule == 'network' and policy.ji2024_runtime_s(n) == 0.002


def test_inference_path_does_not_import_torch(repo_root):
    code = ('import sys; import hlwnet_ros.learning.atcnn_inference, hlwnet_ros.policies.atcnn;'
            ' assert "torch" not in sys.modules, "torch imported"')
    subprocess.run([sys.executable, '-c', code], check=True, cwd=repo_root)


def test_subnormal_weights_are_flushed_without_changing_outputs(arrays):
    tiny = np.finfo(np.float32).tiny
    arrays = {k: v.copy() for k, v in arrays.items()}
    arrays['cond0_weight'][:, ::7] = tiny / 4  # subnormal, as weight decay leaves them
    model = AtcnnModel(arrays, {'kind': 'atcnn'})
    assert not np.any((model.layers[0][0] != 0) & (np.abs(model.layers[0][0]) < tiny))
    sinr, rates = _snapshot(20, seed=5)
    np.testing.assert_allclose(model.probabilities_all(sinr, rates),
                               torch_probabilities(arrays, mirror_all(sinr, rates)), atol=TOL)
