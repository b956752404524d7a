"""The ``rnn-atcnn`` policy (RNN-ATCNN): ATCNN hosts, intervals from one RNN for all APs.

The paper's Fig. 12 baseline: as MS-ATCNN (each UE at its own update instants gets its
host from ATCNN), but the next interval comes from a recurrent network over the UE's last
10 steps of [SINR to the new host, movement angle, speed] (:mod:`hlwnet_ros.learning.
rnn_inference`, reconstructed from the UE's current state), one model for every AP type.
Each UE's hidden state is carried from one of its decisions to the next, as the authors'
inference carried it (their one state shared by all UEs is kept per UE here); option
``rnn_carry_hidden=false`` starts every window from zero, as in training.

Options: ``rnn_model`` (file, default the shipped ``rnn_<scenario>.npz``), ``atcnn_model``,
``rnn_carry_hidden`` (default true).
"""

import numpy as np

from hlwnet_ros.learning.rnn_inference import RnnModel, window_features
from hlwnet_ros.physics.channel import make_channel
from hlwnet_ros.physics.geometry import ap_positions
from hlwnet_ros.policies.atcnn import atcnn_hosts, check_atcnn_ues, load_atcnn
from hlwnet_ros.policies.base import Decision, Observation, Policy, PolicyContext

#: The authors' runtimes used as delays (mytopo): ATCNN 2 ms + the interval model 164 us.
JI2024_RUNTIME_S = 0.002 + 0.000164


class RnnAtcnnPolicy(Policy):
    """User-centric ATCNN with RNN update intervals."""

    name = 'rnn-atcnn'
    summary = "RNN-ATCNN: ATCNN hosts, intervals from one RNN over the UE's last 10 steps"
    schedule = 'user'

    def __init__(self, ctx: PolicyContext):
        """Load ATCNN and the RNN (errors name the file)."""
        super().__init__(ctx)
        check_atcnn_ues(ctx.n_ues)
        self.atcnn = load_atcnn(ctx)
        self.rnn = RnnModel.load(ctx.options.get('rnn_model'), self.scenario)
        self.carry = bool(ctx.options.get('rnn_carry_hidden', True))
        self.channel = make_channel(self.scenario)  # the map is held once per process
        self.ap_xy = ap_positions(self.scenario)[:, :2]
        self.hidden = self.rnn.initial_state(ctx.n_ues)
        """(L, N, H) each UE's hidden state after its last decision."""

    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """ATCNN host and RNN interval for each due UE."""
        ues = np.asarray(ues, dtype=np.int64)
        hosts = atcnn_hosts(self.atcnn, obs, ues)
        windows = window_features(self.channel, obs.positions[ues], obs.velocities[ues],
                                  hosts, self.ap_xy, self.scenario, self.rnn.window)
        h0 = self.hidden[:, ues] if self.carry else None
        intervals, h = self.rnn.predict(windows, h0)
        self.hidden[:, ues] = h
        return Decision(hosts=hosts, next_interval_s=intervals)

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' ATCNN + interval-model runtime (2.164 ms), seconds."""
        return JI2024_RUNTIME_S
