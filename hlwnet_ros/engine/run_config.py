"""The run: everything besides the scenario that determines one ``hlwnet simulate`` call.

A :class:`RunConfig` fixes the policy, its update interval, the UE population, the mobility
model, the run length, the seed, the number of trials and how decisions see the network
(condition information and runtime lag). It is validated on construction; every error names
the command-line flag and the allowed range.
"""

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Optional

from hlwnet_ros.engine.scheduler import round_steps
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.scenario import PRESETS, Scenario

#: Largest UE count accepted (the paper's range is 10..100).
MAX_UES = 500
#: Largest mean speed accepted, m/s (the paper's evaluation range is 1..5 m/s).
MAX_SPEED_MPS = 5.0
#: Longest run accepted, seconds (one hour of 10 ms steps).
MAX_DURATION_S = 3600.0
#: Most trials accepted in one call.
MAX_TRIALS = 10000

CONDITION_INFO = ('oracle', 'last-reported')
RUNTIME_LAG = ('ideal', 'measured', 'ji2024')


@dataclass(frozen=True)
class RunConfig:
    """One simulation request (MODEL.md §5, §7, §8.3-8.4); validated in ``__post_init__``."""

    policy: str
    """Registry name of the load-balancing policy (``--policy``), e.g. ``gt``, ``sss``."""
    interval_s: Optional[float] = None
    """Update interval of a network-centric policy, seconds (``--interval``); required for
    ``schedule = 'network'`` policies, rejected for user-centric ones. Rounded to whole steps."""
    ues: int = 50
    """Number of UEs N_u (``--ues``), 1..500 (the paper uses 10..100)."""
    speed_mps: float = 1.0
    """Average UE speed v-bar, m/s (``--speed``), in (0, 5]; each UE draws its own speed from
    {0.1, 0.2, ..., 2 v-bar} m/s (MODEL.md §5)."""
    mobility: str = 'rwp'
    """Mobility model (``--mobility``): a name from ``hlwnet_ros.mobility.MOBILITY_MODELS``."""
    duration_s: float = 10.0
    """Simulated time of one trial, seconds (``--duration``); rounded to whole steps."""
    seed: int = 0
    """Seed of trial 0 (``--seed``); trial k uses ``seed + k``."""
    trials: int = 1
    """Number of independent trials (``--trials``)."""
    condition_info: str = 'oracle'
    """What a decision sees (``--condition-info``): ``oracle`` (every UE's current state) or
    ``last-reported`` (other UEs' state as of their own last update)."""
    runtime_lag: str = 'ideal'
    """Delay between a decision's snapshot and its effect (``--runtime-lag``): ``ideal`` (0),
    ``measured`` (our own wall-clock runtime) or ``ji2024`` (the authors' runtimes, §7.1)."""
    scenario: Scenario = PRESETS['ji2024']
    """The physical set-up and modelling choices (``--scenario``, ``--set``)."""
    policy_options: dict = field(default_factory=dict)
    """Policy-specific options passed to the policy (e.g. ``msnn_criterion``)."""

    def __post_init__(self):
        """Validate every field; raises :class:`ConfigError` naming the flag."""
        _check_int('--ues', self.ues, 1, MAX_UES)
        _check_number('--speed', self.speed_mps, 0.0, MAX_SPEED_MPS, lo_open=True)
        _check_number('--duration', self.duration_s, 0.0, MAX_DURATION_S, lo_open=True)
        _check_int('--seed', self.seed, 0, 2**63 - 1 - MAX_TRIALS)
        _check_int('--trials', self.trials, 1, MAX_TRIALS)
        _check_choice('--condition-info', self.condition_info, CONDITION_INFO)
        _check_choice('--runtime-lag', self.runtime_lag, RUNTIME_LAG)
        if not isinstance(self.scenario, Scenario):
            raise ConfigError(f'scenario must be a Scenario, got {type(self.scenario).__name__}')
        if not isinstance(self.policy_options, dict):
            raise ConfigError('policy_options must be a mapping of option names to values')
        if self.n_steps < 1:
            raise ConfigError(f'--duration {self.duration_s} s is shorter than one step '
                              f'({self.scenario.step_s} s)')
        _check_mobility(self.mobility)
        self._check_interval(policy_schedule(self.policy))
        from hlwnet_ros.policies.registry import check_options
        check_options(self.policy, self.policy_options)

    def _check_interval(self, schedule: str) -> None:
        if schedule == 'user':
            if self.interval_s is not None:
                raise ConfigError(f'--interval does not apply to policy {self.policy!r}: it is '
                                  'user-centric and sets each UE\'s own update interval')
            return
        if self.interval_s is None:
            raise ConfigError(f'--interval is required for the network-centric policy '
                              f'{self.policy!r} (seconds between decisions for all UEs)')
        _check_number('--interval', self.interval_s, self.scenario.step_s, MAX_DURATION_S)

    # --- derived quantities ---------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """Number of simulation steps of one trial."""
        return int(round_steps(self.duration_s, self.scenario.step_s))

    @property
    def interval_steps(self) -> Optional[int]:
        """The network-centric update interval in whole steps (None for user-centric)."""
        if self.interval_s is None:
            return None
        return max(1, int(round_steps(self.interval_s, self.scenario.step_s)))

    def replace(self, **changes) -> 'RunConfig':
        """Return a copy with ``changes`` applied (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Plain-dict form (JSON safe) with the full scenario and its physics hash."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out['scenario'] = self.scenario.to_dict()
        out['physics_hash'] = self.scenario.physics_hash()
        out['policy_options'] = dict(self.policy_options)
        out['n_steps'] = self.n_steps
        out['step_s'] = self.scenario.step_s
        return out


def policy_schedule(name: str) -> str:
    """Return ``'network'`` or ``'user'`` for a registered policy; ConfigError if unknown."""
    from hlwnet_ros.policies.registry import get_policy_class
    if not isinstance(name, str):
        raise ConfigError(f'--policy must be a policy name, got {name!r}')
    try:
        cls = get_policy_class(name)
    except ConfigError as exc:
        raise ConfigError(f'--policy: {exc}') from None
    return cls.schedule


def _check_mobility(name) -> None:
    from hlwnet_ros.mobility import MOBILITY_MODELS
    if name not in MOBILITY_MODELS:
        raise ConfigError(f'--mobility must be one of {", ".join(MOBILITY_MODELS)}; '
                          f'got {name!r}')


def _check_int(flag: str, value, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f'{flag} must be an integer in [{lo}, {hi}], got {value!r}')
    if not lo <= value <= hi:
        raise ConfigError(f'{flag} = {value} is out of range [{lo}, {hi}]')


def _check_number(flag: str, value, lo: float, hi: float, lo_open: bool = False) -> None:
    span = f'{"(" if lo_open else "["}{lo:g}, {hi:g}]'
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f'{flag} must be a finite number in {span}, got {value!r}')
    if (value <= lo if lo_open else value < lo) or value > hi:
        raise ConfigError(f'{flag} = {value:g} is out of range {span}')


def _check_choice(flag: str, value, choices) -> None:
    if value not in choices:
        raise ConfigError(f'{flag} must be one of {", ".join(choices)}; got {value!r}')
