"""The ``atcnn`` policy: the trained ATCNN decides every UE every ``--interval``.

Each UE is decided as the target with all other UEs as its condition, from the observation's
SINR and rate rows (oracle or last-reported, as the engine built them). The model is the
shipped one of the scenario preset unless the option ``atcnn_model=PATH`` names another; its
scenario hash must match.
"""

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning.mirror import N_SLOTS
from hlwnet_ros.policies.base import Decision, Observation, Policy

#: The authors' ATCNN runtime per decision round used as the delay constant (mytopo
#: ``runtime_ATCNN``), seconds.
JI2024_ATCNN_RUNTIME_S = 0.002
#: Below this fraction of the UEs, deciding them one by one beats the batched pass.
SINGLE_FRACTION = 0.05


def load_atcnn(ctx):
    """The :class:`AtcnnModel` of a policy context (option ``atcnn_model`` or the shipped)."""
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel

    return AtcnnModel.load(ctx.options.get('atcnn_model'), ctx.scenario)


def check_atcnn_ues(n_ues: int) -> None:
    """Raise :class:`ConfigError` if ATCNN cannot decide for ``n_ues`` UEs."""
    if not 1 <= n_ues <= N_SLOTS:
        raise ConfigError(f'--ues = {n_ues} is out of range for the ATCNN policies: '
                          f'1 <= ues <= {N_SLOTS} (the mirror mapping has {N_SLOTS} slots)')


def atcnn_hosts(model, obs: Observation, ues: np.ndarray) -> np.ndarray:
    """ATCNN host AP of each UE in ``ues`` given the observation of all UEs."""
    ues = np.asarray(ues, dtype=np.int64)
    n = len(obs.rates_mbps)
    if n == 1:
        # A lone UE has every AP to itself: the best link is optimal.
        return np.full(len(ues), int(np.argmax(obs.capacity_mbps[0])), dtype=np.int64)
    if len(ues) <= max(1, SINGLE_FRACTION * n):
        return np.array([model.decide_one(obs.sinr_db, obs.rates_mbps, int(u)) for u in ues],
                        dtype=np.int64)
    return model.decide_all(obs.sinr_db, obs.rates_mbps)[ues]


class AtcnnPolicy(Policy):
    """Network-centric ATCNN (ji2023adaptive) on the trained model."""

    name = 'atcnn'
    summary = ('ATCNN: the trained target-condition network decides every UE every '
               '--interval (mirror mapping to 100 slots)')
    schedule = 'network'

    def __init__(self, ctx):
        super().__init__(ctx)
        check_atcnn_ues(ctx.n_ues)
        self.model = load_atcnn(ctx)

    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """Decide the UEs ``ues``, each as the target against all others."""
        return Decision(hosts=atcnn_hosts(self.model, obs, ues))

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' ATCNN delay constant (2 ms), seconds."""
        return JI2024_ATCNN_RUNTIME_S
