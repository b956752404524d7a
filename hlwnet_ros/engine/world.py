"""The world of one trial: UE mobility, traffic and the channel they see, step by step.

:class:`World` owns the mobility model (positions, velocities), the data-rate requirements
(drawn once per trial, as in the authors' code) and the channel (SINR and link capacity at the
current positions). It knows nothing about policies or associations, so the engine and the
node graph's room_sim node can both drive it and see identical states.

Seeding (docs/architecture.md): a trial seed ``s`` is split by
``np.random.SeedSequence(s).spawn(3)`` into the generators for [mobility (including the speed
draw), traffic, policy], so the same seed gives the same traces whatever the policy.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from hlwnet_ros.mobility import draw_speeds, make_mobility
from hlwnet_ros.physics.capacity import capacity_mbps
from hlwnet_ros.physics.channel import make_channel
from hlwnet_ros.scenario import Scenario
from hlwnet_ros.traffic import draw_rates

#: In-process channel cache, keyed by (physics hash, channel mode, cache dir): a map is
#: loaded from disk once per process, not once per trial.
_CHANNELS = {}


def trial_generators(seed: int) -> tuple:
    """Return the (mobility, traffic, policy) generators of the trial seeded ``seed``."""
    mob, traffic, policy = np.random.SeedSequence(seed).spawn(3)
    return (np.random.default_rng(mob), np.random.default_rng(traffic),
            np.random.default_rng(policy))


def get_channel(sc: Scenario, cache_dir: Optional[str] = None):
    """Return the (process-wide cached) channel of ``sc`` (map built or loaded on first use)."""
    key = (sc.physics_hash(), sc.channel_mode, cache_dir)
    if key not in _CHANNELS:
        _CHANNELS[key] = make_channel(sc, cache_dir=cache_dir)
    return _CHANNELS[key]


@dataclass
class WorldState:
    """What is true at one step (the world binds new arrays at each step, never mutates)."""

    step: int
    """Step index n."""
    time_s: float
    """Simulation time n * step_s, seconds."""
    positions: np.ndarray
    """(N, 2) UE positions, metres."""
    velocities: np.ndarray
    """(N, 2) UE velocities, m/s."""
    sinr_db: np.ndarray
    """(N, A) clipped SINR of every UE to every AP, dB."""
    capacity_mbps: np.ndarray
    """(N, A) link capacity, Mbps."""
    rates_mbps: np.ndarray
    """(N,) data-rate requirement, Mbps."""


class World:
    """Mobility + traffic + channel of one trial, advanced one step at a time.

    Args:
        sc: the scenario.
        n_ues: number of UEs.
        speed_mps: average speed v-bar; per-UE speeds come from ``draw_speeds``.
        mobility: mobility model name (``rwp``, ``gauss-markov``, ``random-walk``).
        mobility_rng: generator for the speed draw and the mobility model.
        traffic_rng: generator for the data-rate requirements.
        channel: a :class:`~hlwnet_ros.physics.channel.Channel`, or any object with
            ``sinr_db(xy)``; default: :func:`get_channel` of ``sc``.
    """

    def __init__(self, sc: Scenario, n_ues: int, speed_mps: float, mobility: str,
                 mobility_rng: np.random.Generator, traffic_rng: np.random.Generator,
                 channel=None):
        self.scenario = sc
        self.n_ues = n_ues
        self.channel = channel if channel is not None else get_channel(sc)
        speeds = draw_speeds(speed_mps, n_ues, mobility_rng)
        self.mobility = make_mobility(mobility, sc, n_ues, mobility_rng, speeds_mps=speeds)
        self.rates_mbps = np.asarray(draw_rates(sc, n_ues, traffic_rng), dtype=float)
        self.step = 0
        self._observe()

    @classmethod
    def for_trial(cls, cfg, seed: int, channel=None) -> tuple:
        """Build the world of trial ``seed`` of ``cfg``; returns ``(world, policy_rng)``."""
        mob_rng, traffic_rng, policy_rng = trial_generators(seed)
        world = cls(cfg.scenario, cfg.ues, cfg.speed_mps, cfg.mobility, mob_rng, traffic_rng,
                    channel=channel)
        return world, policy_rng

    def _observe(self) -> None:
        self.positions = np.asarray(self.mobility.positions, dtype=float)
        self.velocities = np.asarray(self.mobility.velocities, dtype=float)
        both = getattr(self.channel, 'sinr_and_capacity', None)
        if both is not None:  # a Channel: one lookup gives both
            sinr, capacity = both(self.positions)
        else:  # any object with sinr_db(xy), e.g. a test double
            sinr = self.channel.sinr_db(self.positions)
            capacity = capacity_mbps(sinr, self.scenario)
        self.sinr_db = np.asarray(sinr, dtype=float)
        self.capacity_mbps = np.asarray(capacity, dtype=float)

    @property
    def time_s(self) -> float:
        """Simulation time of the current step, seconds."""
        return self.step * self.scenario.step_s

    def state(self) -> WorldState:
        """The state at the current step (views of the world's arrays)."""
        return WorldState(self.step, self.time_s, self.positions, self.velocities,
                          self.sinr_db, self.capacity_mbps, self.rates_mbps)

    def advance(self) -> None:
        """Move every UE by one step and re-evaluate the channel at the new positions."""
        self.mobility.step(self.scenario.step_s)
        self.step += 1
        self._observe()
