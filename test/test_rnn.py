"""The RNN interval baseline: windows, numpy inference against torch, training, the policy."""

import numpy as np
import pytest

from hlwnet_ros.errors import ConfigError, ModelFileError
from hlwnet_ros.learning import rnn_dataset, rnn_inference
from hlwnet_ros.learning.msnn_features import movement_angle
from hlwnet_ros.learning.rnn_inference import RnnModel
from hlwnet_ros.physics.geometry import ap_positions
from hlwnet_ros.policies.base import Observation, PolicyContext
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']
torch = pytest.importorskip('torch')


class LinearChannel:
    """A channel whose SINR to AP a at (x, y) is a + x + 10 y (easy to predict)."""

    def sinr_db(self, xy):
        xy = np.asarray(xy, dtype=float)
        return np.arange(17)[None, :] + xy[:, :1] + 10 * xy[:, 1:2]


def _random_model(seed=0):
    from hlwnet_ros.learning.rnn_torch import RnnTorch, export_arrays
    torch.manual_seed(seed)
    net = RnnTorch().eval()
    lo, span = np.array([-5.0, 0.0, 0.0]), np.array([40.0, np.pi, 10.0])
    arrays = export_arrays(net, lo, span)
    meta = {'kind': 'rnn', 'scenario_hash': SC.physics_hash(), 'layers': 3, 'window': 10}
    return net, lo, span, RnnModel(arrays, meta)


def test_window_positions_extrapolate_back_and_stay_in_the_room():
    pos = np.array([[5.0, 5.0], [0.02, 9.99]])
    vel = np.array([[1.0, 0.0], [2.0, -1.0]])
    past = rnn_inference.window_positions(pos, vel, 0.01, (10.0, 10.0))
    assert past.shape == (2, 10, 2)
    assert past[0, -1] == pytest.approx([5.0, 5.0])
    assert past[0, 0] == pytest.approx([4.91, 5.0])
    assert past[1].min() >= 0.0 and past[1].max() <= 10.0


def test_window_features_read_the_host_column_angle_and_speed():
    pos, vel = np.array([[2.0, 3.0]]), np.array([[0.0, 3.0]])
    ap_xy = ap_positions(SC)[:, :2]
    win = rnn_inference.window_features(LinearChannel(), pos, vel, np.array([5]), ap_xy, SC)
    past = rnn_inference.window_positions(pos, vel, SC.step_s, (10.0, 10.0))[0]
    assert win[0, :, 0] == pytest.approx(5 + past[:, 0] + 10 * past[:, 1])
    assert win[0, :, 2] == pytest.approx(np.full(10, 3.0))
    angle = movement_angle(past, np.repeat(vel, 10, axis=0), np.repeat(ap_xy[[5]], 10, axis=0))
    assert win[0, :, 1] == pytest.approx(angle)


@pytest.mark.parametrize('seed', [0, 1])
def test_numpy_inference_matches_torch_with_carried_state(seed):
    net, lo, span, model = _random_model(seed)
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(-5, 35, 50), rng.uniform(0, np.pi, 50),
                         rng.uniform(0, 10, 50)]).reshape(5, 10, 3)
    h0 = rng.normal(size=(3, 5, 32)) * 0.3
    ours, h = model.predict(x, h0)
    xn = torch.as_tensor((x - lo) / span, dtype=torch.float32)
    with torch.no_grad():
        out, h_t = net(xn, torch.as_tensor(h0, dtype=torch.float32))
    assert ours == pytest.approx(np.clip(2.0 * out.double().numpy(), 0.01, 2.0), abs=1e-5)
    assert h == pytest.approx(h_t.double().numpy(), abs=1e-5)
    fresh, _ = model.predict(x)
    assert not np.allclose(fresh, ours)  # the state matters


def test_training_learns_a_speed_rule_and_exports():
    from hlwnet_ros.learning.train_rnn import split_by_trace, train
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    n = 200
    speed = rng.uniform(0.5, 10.0, n)
    x = np.stack([np.column_stack([rng.uniform(5, 30, n), rng.uniform(0, np.pi, n), speed])] * 10,
                 axis=1)
    y = np.clip(2.2 - 0.2 * speed, 0.01, 2.0)
    val = split_by_trace(np.arange(n) // 20, 0.2, 0)
    arrays, metrics, history = train(x, y, val, epochs=12, lr=5e-3, batch_size=40)
    assert len(history) == 12 and history[-1][1] < history[0][1]
    model = RnnModel(arrays, {'layers': metrics['layers'], 'window': 10})
    pred, _ = model.predict(x[val])
    assert np.mean(np.abs(pred - y[val])) == pytest.approx(metrics['val_mae_s'], abs=1e-4)
    assert metrics['val_mae_s'] < np.mean(np.abs(y[val] - y.mean()))


def test_replayed_windows_match_a_generated_label_set(tmp_path):
    from hlwnet_ros.learning.msnn_dataset import MsnnDatasetConfig, generate, load_labels
    cfg = MsnnDatasetConfig(scenario=SC, criterion='ji2024', per_type=2, seed=4, n_ues=12,
                            trace_s=1.0)

    def sss_but_ue0_on_wifi(sinr, rates):
        hosts = np.argmax(sinr, axis=1)
        hosts[0] = SC.wifi_index  # a type-IV sample in every snapshot
        return hosts

    generate(cfg, tmp_path, workers=1, progress=False, decide_all=sss_but_ue0_on_wifi)
    data, meta = load_labels(tmp_path)
    samples = rnn_dataset.build_windows(data, meta)
    assert samples['x'].shape == (len(data['label_s']), 10, 3)
    assert samples['x'][:, -1, 0] == pytest.approx(data['sinr_db'])
    assert samples['x'][:, -1, 2] == pytest.approx(data['speed_mps'])
    data['sinr_db'] = data['sinr_db'] + 1.0
    with pytest.raises(ConfigError, match='replaying'):
        rnn_dataset.build_windows(data, meta)


def test_policy_keeps_a_hidden_state_per_ue(monkeypatch):
    from hlwnet_ros.policies import rnn_atcnn
    _, _, _, model = _random_model()

    class FirstLiFi:
        def decide_all(self, sinr_db, rates):
            return np.zeros(len(rates), dtype=np.int64)

        def decide_one(self, sinr_db, rates, target):
            return 0

    monkeypatch.setattr(rnn_atcnn, 'load_atcnn', lambda ctx: FirstLiFi())
    monkeypatch.setattr(rnn_atcnn.RnnModel, 'load', classmethod(lambda cls, p, s: model))
    ctx = PolicyContext(scenario=SC, n_ues=3, rng=np.random.default_rng(0))
    policy = rnn_atcnn.RnnAtcnnPolicy(ctx)
    rng = np.random.default_rng(1)
    obs = Observation(step=0, time_s=0.0, sinr_db=rng.uniform(0, 30, (3, 17)),
                      capacity_mbps=np.ones((3, 17)), rates_mbps=np.full(3, 50.0),
                      association=np.zeros(3, dtype=np.int64),
                      positions=rng.uniform(1, 9, (3, 2)), velocities=rng.normal(size=(3, 2)))
    first = policy.decide(obs, np.array([0, 2]))
    assert first.hosts.tolist() == [0, 0]
    assert np.all((first.next_interval_s >= 0.01) & (first.next_interval_s <= 2.0))
    assert np.all(policy.hidden[:, 1] == 0) and np.any(policy.hidden[:, 0] != 0)
    again = policy.decide(obs, np.array([0]))
    assert again.next_interval_s[0] != pytest.approx(first.next_interval_s[0], abs=1e-12)


def test_missing_or_wrong_model_files_are_model_file_errors(tmp_path):
    with pytest.raises(ModelFileError, match='not found'):
        RnnModel.load(tmp_path / 'nope.npz', SC)
    from hlwnet_ros.learning.model_files import save_model
    save_model(tmp_path / 'bad.npz', {'w_out': np.zeros((1, 4))},
               {'kind': 'rnn', 'scenario_hash': SC.physics_hash(), 'layers': 1})
    with pytest.raises(ModelFileError, match='lacks arrays'):
        RnnModel.load(tmp_path / 'bad.npz', SC)
