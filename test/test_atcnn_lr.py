"""ATCNN@LR: the paper's linear speed-to-interval rule and the ``atcnn-lr`` policy."""

import numpy as np
import pytest

from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.scheduler import round_steps
from hlwnet_ros.engine.simulation import TrialRunner
from hlwnet_ros.experiments.runner import ensure_policies
from hlwnet_ros.policies import atcnn_lr
from hlwnet_ros.policies.base import Observation, PolicyContext
from hlwnet_ros.scenario import PRESETS


class FirstLiFi:
    """Stand-in ATCNN: every UE to LiFi AP 0 (enough to test the schedule)."""

    def decide_all(self, sinr_db, rates_mbps):
        return np.zeros(len(rates_mbps), dtype=np.int64)

    def decide_one(self, sinr_db, rates_mbps, target):
        return 0


@pytest.fixture
def policy(monkeypatch):
    monkeypatch.setattr(atcnn_lr, 'load_atcnn', lambda ctx: FirstLiFi())
    ctx = PolicyContext(scenario=PRESETS['ji2024'], n_ues=4, rng=np.random.default_rng(0))
    return atcnn_lr.AtcnnLrPolicy(ctx)


def test_the_line_passes_the_footnote_points_and_is_clipped():
    got = atcnn_lr.lr_interval_s([0.0, 1.0, 5.5, 10.0, 20.0])
    assert got == pytest.approx([2.0, 2.0, 1.005, 0.01, 0.01])
    assert np.all(np.diff(atcnn_lr.lr_interval_s(np.linspace(1, 10, 50))) < 0)


def test_decide_gives_the_host_and_the_speed_interval(policy):
    speeds = np.array([0.5, 1.0, 4.0, 12.0])
    obs = Observation(step=0, time_s=0.0, sinr_db=np.zeros((4, 17)),
                      capacity_mbps=np.ones((4, 17)), rates_mbps=np.full(4, 50.0),
                      association=np.zeros(4, dtype=np.int64), positions=np.ones((4, 2)),
                      velocities=np.column_stack([np.zeros(4), speeds]))
    decision = policy.decide(obs, np.array([1, 2, 3]))
    assert decision.hosts.tolist() == [0, 0, 0]
    assert decision.next_interval_s == pytest.approx(atcnn_lr.lr_interval_s(speeds[1:]))
    assert policy.schedule == 'user' and policy.ji2024_runtime_s(50) == pytest.approx(0.002)


def test_in_the_engine_each_ue_renews_at_its_speed_interval(policy):
    ensure_policies()
    booked = []  # (step, ue, interval_s, speed at the decision)
    decide = policy.decide

    def spy(obs, ues):
        decision = decide(obs, ues)
        speed = np.hypot(*obs.velocities[ues].T)
        booked.extend(zip([obs.step] * len(ues), ues, decision.next_interval_s, speed))
        return decision

    policy.decide = spy
    cfg = RunConfig(policy='atcnn-lr', ues=4, speed_mps=5.0, duration_s=3.0)
    TrialRunner(cfg, 3, policy=policy).run()
    for ue in range(4):
        rows = [b for b in booked if b[1] == ue]
        assert rows[0][0] == 0 and len(rows) >= 2
        for (step, _, interval, speed), (nxt, *_) in zip(rows, rows[1:]):
            assert interval == pytest.approx(float(atcnn_lr.lr_interval_s(speed)))
            assert nxt - step == int(round_steps(interval, 0.01))
