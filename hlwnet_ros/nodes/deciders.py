"""What a UE agent runs for its own UE: one decider per agent-side policy.

A decider wraps the policy's pure-core pieces for one UE: ``decide(obs, ue)`` returns the
UE's host and its next update interval (``None`` when the interval comes from the host AP's
MSNN service, as in MS-ATCNN). The observation is the one the engine would build
(``oracle`` or ``last-reported``). Network-centric policies without a decider here (GT)
run in ``lb_controller``, and the agents follow its host assignments.

Every decider is free of numba and torch, so an agent process stays small.
"""

import abc
import math

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning.msnn_features import movement_angle_one
from hlwnet_ros.physics.geometry import ap_positions
from hlwnet_ros.policies.atcnn import JI2024_ATCNN_RUNTIME_S, check_atcnn_ues
from hlwnet_ros.policies.base import PolicyContext
from hlwnet_ros.policies.sss import JI2024_SSS_RUNTIME_S, sss_hosts

#: The authors' MSNN runtime (mytopo), seconds; the same constant as
#: ``policies.ms_atcnn.JI2024_MSNN_RUNTIME_S`` (that module imports numba; a test keeps
#: the two equal).
JI2024_MSNN_RUNTIME_S = 0.000164


class Decider(abc.ABC):
    """One UE's side of a policy.

    Attributes:
        schedule: ``'user'`` (each decision books the next) or ``'network'`` (every
            ``interval_s``, all UEs on the same steps).
        needs_network: a decision needs the network snapshot, not just the UE's own row.
        asks_msnn: the interval comes from the host AP's ``get_update_interval``.
    """

    schedule = 'user'
    needs_network = False
    asks_msnn = False

    def __init__(self, params):
        self.params = params
        self.scenario = params.scenario

    @abc.abstractmethod
    def decide(self, obs, ue: int):
        """``(host, next interval s or None)`` of UE ``ue`` on the observation ``obs``."""

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' runtime of one decision (``--runtime-lag ji2024``), seconds."""
        return 0.0


class NetworkDecider(Decider):
    """A network-centric policy run per UE at the fixed interval."""

    schedule = 'network'

    def __init__(self, params):
        super().__init__(params)
        if params.interval_s is None:
            raise ConfigError(f'parameter interval_s: the network-centric policy '
                              f'{params.policy!r} needs an update interval > 0 s')


class SssDecider(NetworkDecider):
    """``sss``: the strongest AP."""

    def decide(self, obs, ue):
        """Argmax of the UE's SINR row."""
        return int(sss_hosts(obs.sinr_db[ue:ue + 1])[0]), self.params.interval_s

    def ji2024_runtime_s(self, n_ues):
        """42 us."""
        return JI2024_SSS_RUNTIME_S


class SssTttDecider(Decider):
    """``sss-ttt``: the policy object itself, asked for one UE (its state is per UE)."""

    def __init__(self, params):
        super().__init__(params)
        from hlwnet_ros.policies.sss_ttt import SssTttPolicy
        ctx = PolicyContext(scenario=params.scenario, n_ues=params.n_ues,
                            rng=np.random.default_rng(0), options=dict(params.policy_options))
        self.policy = SssTttPolicy(ctx)

    def decide(self, obs, ue):
        """Advance the UE's time-to-trigger timers; host and a one-step interval."""
        decision = self.policy.decide(obs, np.array([ue]))
        return int(decision.hosts[0]), float(decision.next_interval_s[0])

    def ji2024_runtime_s(self, n_ues):
        """42 us."""
        return JI2024_SSS_RUNTIME_S


class _AtcnnHost:
    """The ATCNN host decision of ``policies.atcnn.atcnn_hosts`` for one target UE."""

    needs_network = True

    def _load_atcnn(self, params):
        from hlwnet_ros.learning.atcnn_numpy import NumpyAtcnn
        self.atcnn = NumpyAtcnn.load(params.policy_options.get('atcnn_model'), params.scenario)
        if 1 < params.n_ues <= self.atcnn.n_slots:
            self.atcnn.slot_weights(params.n_ues)  # fold now (~5 ms), not at the first update

    def atcnn_host(self, obs, ue):
        if len(obs.rates_mbps) == 1:  # a lone UE: the best link is optimal
            return int(np.argmax(obs.capacity_mbps[0]))
        return self.atcnn.decide_one(obs.sinr_db, obs.rates_mbps, ue)


class AtcnnDecider(_AtcnnHost, NetworkDecider):
    """``atcnn``: ATCNN every interval."""

    def __init__(self, params):
        super().__init__(params)
        check_atcnn_ues(params.n_ues)
        self._load_atcnn(params)

    def decide(self, obs, ue):
        """ATCNN host; the fixed interval."""
        return self.atcnn_host(obs, ue), self.params.interval_s

    def ji2024_runtime_s(self, n_ues):
        """2 ms."""
        return JI2024_ATCNN_RUNTIME_S


class AtcnnLrDecider(_AtcnnHost, Decider):
    """``atcnn-lr``: ATCNN host, interval linear in the UE's speed."""

    def __init__(self, params):
        super().__init__(params)
        check_atcnn_ues(params.n_ues)
        self._load_atcnn(params)

    def decide(self, obs, ue):
        """ATCNN host; the speed's interval."""
        from hlwnet_ros.policies.atcnn_lr import lr_interval_s
        speed = math.hypot(*obs.velocities[ue])
        return self.atcnn_host(obs, ue), float(lr_interval_s(speed))

    def ji2024_runtime_s(self, n_ues):
        """2 ms."""
        return JI2024_ATCNN_RUNTIME_S


class MsAtcnnDecider(_AtcnnHost, Decider):
    """``ms-atcnn``: ATCNN host here, the interval from the new host's MSNN (its AP)."""

    asks_msnn = True

    def __init__(self, params):
        super().__init__(params)
        from hlwnet_ros.learning.msnn_labels import CRITERIA, DEFAULT_CRITERION
        criterion = params.policy_options.get('msnn_criterion', DEFAULT_CRITERION)
        if criterion not in CRITERIA:
            raise ConfigError(f'--msnn-criterion must be one of {" | ".join(CRITERIA)}; '
                              f'got {criterion!r}')
        self._load_atcnn(params)
        self.ap_xy = ap_positions(params.scenario)[:, :2]

    def decide(self, obs, ue):
        """ATCNN host; the interval is asked for (:meth:`msnn_inputs`)."""
        return self.atcnn.decide_one(obs.sinr_db, obs.rates_mbps, ue), None

    def msnn_inputs(self, obs, ue, host):
        """``(SINR to host dB, theta rad, speed m/s)`` of UE ``ue`` (Alg. 1, step 3)."""
        x, y = obs.positions[ue]
        vx, vy = obs.velocities[ue]
        theta = movement_angle_one(x, y, vx, vy, *self.ap_xy[host])
        return float(obs.sinr_db[ue, host]), theta, math.hypot(vx, vy)

    def ji2024_runtime_s(self, n_ues):
        """ATCNN 2 ms + MSNN 164 us."""
        return JI2024_ATCNN_RUNTIME_S + JI2024_MSNN_RUNTIME_S


#: Policies the UE agents decide themselves; any other runs in lb_controller.
AGENT_DECIDERS = {
    'sss': SssDecider,
    'sss-ttt': SssTttDecider,
    'atcnn': AtcnnDecider,
    'atcnn-lr': AtcnnLrDecider,
    'ms-atcnn': MsAtcnnDecider,
}


def uses_controller(policy: str) -> bool:
    """Whether ``policy`` is decided by ``lb_controller`` (for all UEs) rather than agents."""
    return policy not in AGENT_DECIDERS


def make_decider(params) -> Decider:
    """The decider of ``params.policy`` (ConfigError for controller-run policies)."""
    if uses_controller(params.policy):
        raise ConfigError(f'policy {params.policy!r} is decided by lb_controller, not by the '
                          'UE agents')
    return AGENT_DECIDERS[params.policy](params)
