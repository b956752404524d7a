"""The ``ms-atcnn`` policy (paper Alg. 1) on scripted cases, alone and in the engine."""

import math

import numpy as np
import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.simulation import TrialRunner
from hlwnet_ros.errors import ConfigError, ModelFileError
from hlwnet_ros.learning.msnn_features import FEATURES
from hlwnet_ros.learning.msnn_inference import MsnnModel, MsnnSet
from hlwnet_ros.policies.base import Observation, PolicyContext
from hlwnet_ros.policies.ms_atcnn import MsAtcnnPolicy
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']
#: Constant MSNN interval per AP type (I centre, II edge, III corner, IV WiFi), seconds.
TYPE_INTERVAL_S = {1: 0.30, 2: 0.50, 3: 0.70, 4: 0.20}
CENTRE, EDGE, CORNER, WIFI = 5, 1, 0, 16  # 0-based AP indices of each type


def _constant_model(seconds: float) -> MsnnModel:
    p = seconds / 2.0
    arrays = {'w1': np.zeros((16, 3)), 'b1': np.zeros(16), 'w2': np.zeros((4, 16)),
              'b2': np.zeros(4), 'w3': np.zeros((1, 4)), 'b3': np.array([math.log(p / (1 - p))])}
    return MsnnModel(arrays, {'features': FEATURES})


def _speed_model() -> MsnnModel:
    """T = 2 sigmoid(2 - speed): the interval falls with the UE's own speed."""
    w1 = np.zeros((16, 3))
    w1[0, 2] = 1.0
    w2 = np.zeros((4, 16))
    w2[0, 0] = 1.0
    arrays = {'w1': w1, 'b1': np.zeros(16), 'w2': w2, 'b2': np.zeros(4),
              'w3': np.array([[-1.0, 0, 0, 0]]), 'b3': np.array([2.0])}
    return MsnnModel(arrays, {'features': FEATURES})


class ScriptedAtcnn:
    """The k-th decision of UE j returns ``script[j][k]`` (the last entry repeats)."""

    def __init__(self, script):
        self.script = script
        self.calls = {j: 0 for j in script}

    def _next(self, j):
        seq = self.script[j]
        host = seq[min(self.calls[j], len(seq) - 1)]
        self.calls[j] += 1
        return host

    def decide_one(self, sinr_db, rates_mbps, target):
        return self._next(int(target))

    def decide_all(self, sinr_db, rates_mbps):
        return np.array([self._next(j) for j in range(len(rates_mbps))])


def _policy(n_ues, script, msnn=None, **options):
    ctx = PolicyContext(scenario=SC, n_ues=n_ues, rng=np.random.default_rng(0),
                        options=options)
    msnn = msnn or MsnnSet({t: _constant_model(s) for t, s in TYPE_INTERVAL_S.items()})
    return MsAtcnnPolicy(ctx, atcnn=ScriptedAtcnn(script), msnn=msnn)


def _obs(n, t=0.0, velocities=None, positions=None):
    return Observation(step=int(round(t / 0.01)), time_s=t, sinr_db=np.zeros((n, SC.n_aps)),
                       capacity_mbps=np.ones((n, SC.n_aps)), rates_mbps=np.full(n, 50.0),
                       association=np.zeros(n, dtype=np.int64),
                       positions=np.full((n, 2), 5.0) if positions is None else positions,
                       velocities=np.zeros((n, 2)) if velocities is None else velocities)


SCRIPT = {0: [CENTRE, CENTRE, EDGE, EDGE, WIFI], 1: [CORNER]}


def test_scripted_loop_handovers_and_intervals():
    """Alg. 1 by hand: next update at t0 + T_k, T_k from the MSNN of the new host's type."""
    policy = _policy(2, SCRIPT)
    due = {0: 0.0, 1: 0.0}
    log = {0: [], 1: []}
    handovers = 0
    for step in range(200):
        t = round(step * 0.01, 2)
        ues = np.array([j for j in (0, 1) if due[j] <= t + 1e-9])
        if not len(ues):
            continue
        decision = policy.decide(_obs(2, t), ues)
        handovers += decision.info['handovers']
        for j, host, interval in zip(ues, decision.hosts, decision.next_interval_s):
            log[j].append((t, int(host), round(float(interval), 6)))
            due[j] = t + interval
    assert log[0] == [(0.0, CENTRE, 0.3), (0.3, CENTRE, 0.3), (0.6, EDGE, 0.5),
                      (1.1, EDGE, 0.5), (1.6, WIFI, 0.2), (1.8, WIFI, 0.2)]
    assert log[1] == [(0.0, CORNER, 0.7), (0.7, CORNER, 0.7), (1.4, CORNER, 0.7)]
    assert handovers == 2  # centre -> edge at 0.6 s, edge -> WiFi at 1.6 s


def test_scripted_case_in_the_engine():
    cfg = RunConfig(policy='sss-ttt', ues=2, duration_s=2.0, speed_mps=1.0, seed=3)
    runner = TrialRunner(cfg, 3, policy=_policy(2, SCRIPT))
    result = runner.run()
    # UE 0: 30, 30, 50, 50, 20, 20 steps; UE 1: 70, 70, 70 steps.
    assert result.interval_count == 9
    assert result.mean_update_interval_s == pytest.approx(4.10 / 9)
    assert (result.hho, result.vho) == (1, 1)
    assert runner.association.hosts.tolist() == [WIFI, CORNER]


def test_each_ue_gets_its_own_interval():
    """The authors' loop refreshed every UE with the last UE's state (§8.3): fixed here."""
    msnn = MsnnSet({t: _speed_model() for t in TYPE_INTERVAL_S})
    policy = _policy(3, {0: [CENTRE], 1: [CENTRE], 2: [CENTRE]}, msnn=msnn)
    vel = np.array([[1.0, 0.0], [0.0, 4.0], [6.0, 0.0]])
    decision = policy.decide(_obs(3, velocities=vel), np.array([0, 1, 2]))
    expected = [2.0 / (1.0 + math.exp(-(2.0 - v))) for v in (1.0, 4.0, 6.0)]
    np.testing.assert_allclose(decision.next_interval_s, expected)
    # One UE alone (the per-UE path) gets the same interval as in the batch.
    again = policy.decide(_obs(3, velocities=vel), np.array([1]))
    assert again.next_interval_s[0] == pytest.approx(expected[1])


def test_msnn_sees_the_new_host():
    """Features and type are those of the host ATCNN has just chosen (Alg. 1)."""
    policy = _policy(1, {0: [CENTRE, WIFI]})
    first = policy.decide(_obs(1), np.array([0]))
    second = policy.decide(_obs(1, 0.3), np.array([0]))
    assert first.next_interval_s[0] == pytest.approx(TYPE_INTERVAL_S[1])
    assert second.next_interval_s[0] == pytest.approx(TYPE_INTERVAL_S[4])
    assert (first.info['handovers'], second.info['handovers']) == (0, 1)


def test_bad_criterion_is_a_config_error():
    ctx = PolicyContext(scenario=SC, n_ues=2, rng=np.random.default_rng(0),
                        options={'msnn_criterion': 'magic'})
    with pytest.raises(ConfigError, match='--msnn-criterion'):
        MsAtcnnPolicy(ctx, atcnn=ScriptedAtcnn({0: [0]}))


def test_missing_msnn_models_name_the_file(tmp_path):
    ctx = PolicyContext(scenario=SC, n_ues=2, rng=np.random.default_rng(0),
                        options={'msnn_models': str(tmp_path)})
    from hlwnet_ros.learning.msnn_labels import DEFAULT_CRITERION
    with pytest.raises(ModelFileError, match=f'msnn_{DEFAULT_CRITERION}_type1.npz'):
        MsAtcnnPolicy(ctx, atcnn=ScriptedAtcnn({0: [0]}))


@pytest.mark.parametrize('condition_info', ['oracle', 'last-reported'])
@pytest.mark.parametrize('criterion', ['paper', 'ji2024'])
def test_shipped_models_run_in_the_engine(condition_info, criterion):
    cfg = RunConfig(policy='sss-ttt', ues=10, duration_s=2.0, speed_mps=3.0, seed=1,
                    condition_info=condition_info)
    ctx = PolicyContext(scenario=SC, n_ues=10, rng=np.random.default_rng(0),
                        options={'msnn_criterion': criterion})
    results = [TrialRunner(cfg, 1, policy=MsAtcnnPolicy(ctx)).run() for _ in range(2)]
    first = results[0]
    assert 10 <= first.interval_count <= 10 * 200
    assert 0.01 <= first.mean_update_interval_s <= 2.0
    assert results[1].mean_update_interval_s == first.mean_update_interval_s  # deterministic
    assert results[1].hho == first.hho and results[1].vho == first.vho
