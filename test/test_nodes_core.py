"""The nodes' pure parts: numpy models, deciders, conversions, barrier, live metrics.

No middleware here: these pin down that what runs inside the node processes computes what
the engine computes (the graph-level equality tests then only have to get the messaging
right).
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from hlwnet_ros.engine.metrics import Metrics
from hlwnet_ros.engine.world import World, trial_generators
from hlwnet_ros.learning.atcnn_numpy import NumpyAtcnn
from hlwnet_ros.nodes.barrier import PhaseBarrier
from hlwnet_ros.nodes.conversions import (NetworkState, ap_view, own_row_observation,
                                          raw_step, snapshot_msg, snapshot_state)
from hlwnet_ros.nodes.deciders import AGENT_DECIDERS, uses_controller
from hlwnet_ros.nodes.msnn_numpy import PyMsnn
from hlwnet_ros.nodes.run_params import RunParams
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']


def _world(seed, n_ues, speed=3.0):
    mob, traffic, _ = trial_generators(seed)
    return World(SC, n_ues, speed, 'rwp', mob, traffic)


@pytest.fixture(scope='module')
def atcnn_pair():
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    return AtcnnModel.load(None, SC), NumpyAtcnn.load(None, SC)


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('n_ues', [2, 6, 20])
def test_numpy_atcnn_decides_like_the_engine(atcnn_pair, seed, n_ues):
    """Same host for every target on moving snapshots; logits within float32 rounding."""
    engine, agent = atcnn_pair
    world = _world(seed, n_ues)
    for _ in range(4):
        for _ in range(25):
            world.advance()
        for k in range(n_ues):
            want = engine.probabilities_one(world.sinr_db, world.rates_mbps, k)
            got = agent.logits_one(world.sinr_db, world.rates_mbps, k)
            assert int(np.argmax(got)) == engine.decide_one(world.sinr_db, world.rates_mbps, k)
            probs = np.exp(got - got.max())
            assert np.allclose(probs / probs.sum(), want, atol=1e-5)


def test_numpy_atcnn_equals_the_dense_forward(atcnn_pair):
    """The agent's folded-slot forward gives the dense mirrored forward's probabilities."""
    engine, agent = atcnn_pair
    rng = np.random.default_rng(3)
    for n in (2, 7, 50):
        sinr = rng.uniform(-20.0, 70.0, (n, SC.n_aps))
        rates = rng.uniform(10.0, 500.0, n)
        for target in (0, n - 1):
            logits = agent.logits_one(sinr, rates, target)
            probs = np.exp(logits - logits.max())
            probs /= probs.sum()
            dense = engine.dense_probabilities_one(sinr, rates, target)
            np.testing.assert_allclose(probs, dense, atol=1e-5)


def _msnn_files(folder):
    from hlwnet_ros.bench.graph import placeholder_msnn
    return placeholder_msnn(folder, SC)


def test_python_msnn_equals_the_numba_msnn(tmp_path):
    """The AP's MSNN gives the engine's intervals (to 1e-12 s) on random inputs."""
    from hlwnet_ros.learning.msnn_inference import MsnnSet
    folder = _msnn_files(tmp_path)
    engine = MsnnSet.load('paper', folder, SC)
    rng = np.random.default_rng(5)
    for ap_type in (1, 2, 3, 4):
        mine = PyMsnn.load('paper', ap_type, folder, SC)
        for sinr, theta, speed in zip(rng.uniform(-20, 70, 200), rng.uniform(0, math.pi, 200),
                                      rng.uniform(0, 10, 200)):
            want = engine.predict_one(ap_type, sinr, theta, speed)
            assert abs(mine.interval_s(sinr, theta, speed) - want) < 1e-12


def test_python_msnn_rejects_a_file_of_another_type(tmp_path):
    from hlwnet_ros.errors import ModelFileError
    folder = _msnn_files(tmp_path)
    (folder / 'msnn_paper_type2.npz').replace(folder / 'msnn_paper_type3.npz')
    with pytest.raises(ModelFileError, match='type 2, expected'):
        PyMsnn.load('paper', 3, folder, SC)


def _params(policy, n_ues=6, interval_s=None, **kw):
    return RunParams(scenario=SC, policy=policy, interval_s=interval_s, n_ues=n_ues,
                     speed_mps=1.0, mobility='rwp', duration_s=1.0, seed=0,
                     condition_info='oracle', runtime_lag='ideal', **kw)


def test_deciders_follow_their_policies_schedule_and_runtime():
    """Each agent-side decider has its policy's schedule and the authors' runtime."""
    from hlwnet_ros.learning.msnn_inference import MsnnSet
    from hlwnet_ros.policies.base import PolicyContext
    from hlwnet_ros.policies.registry import POLICIES, get_policy_class
    for name, cls in AGENT_DECIDERS.items():
        if name in POLICIES:
            assert cls.schedule == get_policy_class(name).schedule, name
    assert uses_controller('gt') and not uses_controller('ms-atcnn')
    ctx = PolicyContext(scenario=SC, n_ues=6, rng=np.random.default_rng(0))
    policy = get_policy_class('ms-atcnn')(ctx, atcnn=object(), msnn=MsnnSet({}))
    decider = AGENT_DECIDERS['ms-atcnn'](_params('ms-atcnn'))
    assert decider.ji2024_runtime_s(6) == policy.ji2024_runtime_s(6)


@pytest.mark.parametrize('seed', [3, 4])
def test_sss_ttt_on_its_own_row_equals_the_policy_on_the_whole_network(seed):
    """The agent sees only its ChannelState; the policy's decisions are the same."""
    from hlwnet_ros.engine.observation import ObservationBuilder
    from hlwnet_ros.engine.simulation import make_trial_policy
    from hlwnet_ros.engine.run_config import RunConfig
    n = 5
    cfg = RunConfig(policy='sss-ttt', ues=n, duration_s=1.0)
    policy = make_trial_policy(cfg, np.random.default_rng(0))
    deciders = [AGENT_DECIDERS['sss-ttt'](_params('sss-ttt', n_ues=n)) for _ in range(n)]
    world = _world(seed, n, speed=5.0)
    cs_type = _FakeChannelState
    builder = ObservationBuilder('oracle')
    for step in range(60):
        state = world.state()
        hosts = np.zeros(n, dtype=np.int64)
        whole = policy.decide(builder.build(state, hosts, np.arange(n)), np.arange(n))
        for k, d in enumerate(deciders):
            obs = own_row_observation(step, state.time_s, cs_type(state, k), n)
            host, interval = d.decide(obs, k)
            assert host == whole.hosts[k] and interval == whole.next_interval_s[k]
        world.advance()


class _FakeChannelState:
    """The fields of a ChannelState message."""

    def __init__(self, state, k):
        self.ue_id, self.n_aps = k, state.sinr_db.shape[1]
        self.sinr_db, self.capacity_mbps = state.sinr_db[k], state.capacity_mbps[k]
        self.rate_mbps = state.rates_mbps[k]
        (self.x_m, self.y_m), (self.vx_mps, self.vy_mps) = state.positions[k], \
            state.velocities[k]
        self.host_ap = 0


def test_a_snapshot_travels_bit_for_bit():
    """Snapshot message -> NetworkState gives the world's float64 arrays unchanged."""
    from hlwnet_ros.middleware.msg_types import registry
    snap_type = registry().message_class('hlwnet_msgs/msg/NetworkSnapshot')
    time_type = registry().message_class('builtin_interfaces/msg/Time')
    world = _world(7, 4)
    world.advance()
    hosts = np.array([0, 16, 3, 3])
    msg = snapshot_msg(snap_type, world.state(), hosts, time_type(sec=0, nanosec=10_000_000))
    data = msg.serialize()
    assert raw_step(data) == 1
    back = snapshot_state(snap_type.deserialize(data))
    assert isinstance(back, NetworkState) and back.step == 1 and back.time_s == 0.01
    for name in ('sinr_db', 'capacity_mbps', 'rates_mbps', 'positions', 'velocities'):
        assert np.array_equal(getattr(back, name), getattr(world, name)), name
    assert np.array_equal(back.association, hosts)


def test_ap_view_maps_attached_ues_to_hosts_and_shares():
    class Ap:
        def __init__(self, ues, shares):
            self.attached_ues, self.time_share = ues, shares
    hosts, shares = ap_view({2: Ap([0, 3], [0.5, 0.5]), 16: Ap([1], [1.0])}, 5)
    assert hosts.tolist() == [2, 16, -1, 2, -1]
    assert shares.tolist() == [0.5, 1.0, 0.0, 0.5, 0.0]


def test_barrier_completes_ignores_strays_and_declares_the_late_lost(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr('hlwnet_ros.nodes.barrier.time.monotonic', lambda: clock[0])
    b = PhaseBarrier(timeout_s=5.0)
    b.open(3, [('done', 'ue_0'), ('done', 'ue_1'), ('feedback', 'ue_1')])
    assert b.arrive(3, ('done', 'ue_0')) and not b.complete
    assert not b.arrive(2, ('done', 'ue_1')) and not b.arrive(3, ('done', 'ue_9'))
    assert not b.arrive(3, ('done', 'ue_0')) and b.stray == 3
    assert b.arrive(3, ('feedback', 'ue_1'), 'msg') and b.payloads('feedback') == {'ue_1': 'msg'}
    assert not b.expired()
    clock[0] += 6.0
    assert b.expired() and b.declare_missing_lost() == ['ue_1'] and b.complete
    b.open(4, [('done', 'ue_0'), ('done', 'ue_1')])
    assert b.missing() == [('done', 'ue_0')] and b.lost == {'ue_1': 3}


def test_live_metrics_equal_the_engine_metrics():
    """Feeding the recorder's accumulator the messages of a run gives the engine's result."""
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.nodes.live_metrics import LiveMetrics
    cfg = RunConfig(policy='sss-ttt', ues=3, duration_s=0.05)
    rng = np.random.default_rng(1)
    rates = rng.uniform(1, 50, 3)
    engine = Metrics(3, cfg.n_steps, 0.01, rates)
    live = LiveMetrics(cfg, controlled=False)
    live.set_rates(rates)
    for n in range(cfg.n_steps):
        thr = rng.uniform(0, 60, 3)
        engine.record_step(n, thr, np.zeros(3), np.zeros((3, 2)))
        live.on_throughput(_Msg(step=n, throughput_mbps=thr, association=np.zeros(3)))
        engine.record_decision(1, 0.001, np.array([1]))
        live.on_feedback(_Msg(step=n, ue_id=0, next_interval_s=0.01, decision_runtime_s=0.001))
    engine.record_handovers(1, 0)
    live.on_event(_Msg(kind=1, outcome=0, request_sent=_Stamp(1), response_received=_Stamp(2)))
    a, b = engine.result(0), live.result()
    assert a.scalars() == b.scalars()
    assert live.missing() == ['feedback of UEs [1, 2]']


class _Stamp:
    def __init__(self, ms):
        self.sec, self.nanosec = 0, ms * 1_000_000


class _Msg:
    def __init__(self, **fields):
        self.__dict__.update(fields)


def test_agent_side_modules_import_neither_numba_nor_torch():
    """A UE agent or AP process must stay small (80 MB): no numba, no torch."""
    code = ('import sys; import hlwnet_ros.nodes.ue_agent, hlwnet_ros.nodes.access_point; '
            'heavy = [m for m in ("numba", "torch") if m in sys.modules]; print(heavy)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.strip() == '[]'
