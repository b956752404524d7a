"""The ``atcnn-lr`` policy (ATCNN@LR): ATCNN hosts, update intervals linear in the speed.

The paper's footnote fits a line through two (speed, interval) points, (1 m/s, 2 s) and
(10 m/s, 0.01 s), and clips it to [0.01, 2] s. Each UE, at each of its update instants,
gets its host from ATCNN (as in MS-ATCNN) and its next interval from its current speed:

    T(v) = clip(2 s - (v - 1 m/s) * (2 - 0.01) / 9 s per m/s, 0.01 s, 2 s).

The authors' code fitted (0 m/s, 2 s)-(10 m/s, 0 s) and never applied its clip (MODEL.md
§8.4); the paper's points and the clip are used here.
"""

import numpy as np

from hlwnet_ros.policies.atcnn import (JI2024_ATCNN_RUNTIME_S, atcnn_hosts, check_atcnn_ues,
                                       load_atcnn)
from hlwnet_ros.policies.base import Decision, Observation, Policy, PolicyContext

#: The footnote's reference points (speed m/s, interval s).
SLOW_POINT = (1.0, 2.0)
FAST_POINT = (10.0, 0.01)
#: Clip of the interval, seconds (the MSNN label range).
MIN_INTERVAL_S, MAX_INTERVAL_S = 0.01, 2.0


def lr_interval_s(speed_mps) -> np.ndarray:
    """The ATCNN@LR interval (s) for each speed (m/s), clipped to [0.01, 2] s."""
    (v0, t0), (v1, t1) = SLOW_POINT, FAST_POINT
    slope = (t1 - t0) / (v1 - v0)
    interval = t0 + slope * (np.asarray(speed_mps, dtype=float) - v0)
    return np.clip(interval, MIN_INTERVAL_S, MAX_INTERVAL_S)


class AtcnnLrPolicy(Policy):
    """User-centric ATCNN whose per-UE update interval is a linear function of speed."""

    name = 'atcnn-lr'
    summary = ("ATCNN@LR: ATCNN hosts, each UE's interval linear in its speed "
               '(1 m/s -> 2 s, 10 m/s -> 0.01 s)')
    schedule = 'user'

    def __init__(self, ctx: PolicyContext):
        """Load the ATCNN (option ``atcnn_model`` or the scenario's shipped model)."""
        super().__init__(ctx)
        check_atcnn_ues(ctx.n_ues)
        self.model = load_atcnn(ctx)

    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """ATCNN host and the speed's interval for each due UE."""
        ues = np.asarray(ues, dtype=np.int64)
        hosts = atcnn_hosts(self.model, obs, ues)
        speed = np.hypot(obs.velocities[ues, 0], obs.velocities[ues, 1])
        return Decision(hosts=hosts, next_interval_s=lr_interval_s(speed))

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' ATCNN runtime (2 ms; the line costs nothing), seconds."""
        return JI2024_ATCNN_RUNTIME_S
