"""The load-balancing policy interface shared by the engine and the node graph.

A policy maps what the deciding side knows about the network (an :class:`Observation`) to
host APs. Two kinds exist:

* ``schedule = 'network'``: network-centric; the engine calls :meth:`Policy.decide` for all
  UEs every ``--interval`` seconds (SSS, GT, ATCNN).
* ``schedule = 'user'``: user-centric; each decision also returns the UE's next update
  interval, and the engine calls :meth:`Policy.decide` only for the UEs that are due
  (SSS with time-to-trigger, MS-ATCNN, ATCNN@LR, RNN-ATCNN). ``--interval`` is rejected.
"""

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar, Optional

import numpy as np

from hlwnet_ros.scenario import Scenario


@dataclass
class Observation:
    """The network as the deciding side knows it at one decision instant.

    With ``oracle`` condition information every row is the UE's true current state; with
    ``last-reported`` the rows of UEs that are not deciding now hold their state as of their
    own last update.
    """

    step: int
    """Simulation step index of the snapshot."""
    time_s: float
    """Simulation time of the snapshot, seconds."""
    sinr_db: np.ndarray
    """(N, A) clipped SINR of every UE to every AP, dB."""
    capacity_mbps: np.ndarray
    """(N, A) link capacity, Mbps."""
    rates_mbps: np.ndarray
    """(N,) data-rate requirement, Mbps."""
    association: np.ndarray
    """(N,) current host AP of every UE (-1 = none), as in effect at ``step``."""
    positions: np.ndarray
    """(N, 2) positions, metres."""
    velocities: np.ndarray
    """(N, 2) velocities, m/s."""


@dataclass
class Decision:
    """What a policy decided for the UEs it was asked about."""

    hosts: np.ndarray
    """(K,) chosen host AP of each asked UE, in the order of ``ues``."""
    next_interval_s: Optional[np.ndarray] = None
    """(K,) seconds until each UE's next update (user-centric policies only)."""
    info: dict = field(default_factory=dict)
    """Optional diagnostics (e.g. GT iterations)."""


@dataclass(frozen=True)
class PolicyContext:
    """Everything a policy may need when it is built."""

    scenario: Scenario
    n_ues: int
    rng: np.random.Generator
    interval_s: Optional[float] = None
    options: dict = field(default_factory=dict)
    """Policy-specific options (e.g. ``msnn_criterion``)."""


class Policy(ABC):
    """A load-balancing policy (one instance per run)."""

    name: ClassVar[str]
    """Registry name, e.g. ``'gt'``."""
    summary: ClassVar[str]
    """One line for ``hlwnet policies``."""
    schedule: ClassVar[str] = 'network'
    """``'network'`` (fixed interval, all UEs) or ``'user'`` (per-UE schedule)."""

    def __init__(self, ctx: PolicyContext):
        self.ctx = ctx
        self.scenario = ctx.scenario
        self.rng = ctx.rng

    @abstractmethod
    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """Choose host APs for the UEs ``ues`` (indices into the observation's rows)."""

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' runtime for one decision round (``--runtime-lag ji2024``), seconds."""
        return 0.0
