"""The run's shared parameters, declared the same way on every node.

The orchestrator (or ``ros2 launch``) writes them once into a params file under ``/**``; each
node declares them with :func:`declare_run_params` and gets a validated :class:`RunParams`.
Names follow ``hlwnet run``'s flags (``n_ues`` for ``--ues``, ``speed_mps`` for ``--speed``,
...). ``scenario_set`` and ``policy_options`` hold ``KEY=VALUE`` items separated by ``;``.

Only :meth:`RunParams.run_config` imports the policy's module (it validates the policy the
way ``hlwnet simulate`` does); UE agents and APs stay free of numba by never calling it.
"""

from dataclasses import dataclass, field
from typing import Optional

from hlwnet_ros.engine.run_config import CONDITION_INFO, MAX_DURATION_S, MAX_SPEED_MPS, \
    MAX_UES, RUNTIME_LAG
from hlwnet_ros.engine.scheduler import round_steps
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware.param_checks import in_range, one_of, positive
from hlwnet_ros.scenario import Scenario, load_scenario

#: Default of ``hlwnet run --ues`` (``hlwnet simulate`` defaults to 50).
DEFAULT_UES = 20
#: Seconds a lockstep phase may wait for a node before the node is declared lost.
DEFAULT_STEP_TIMEOUT_S = 30.0
#: Seconds a node waits for a service reply before it gives the call up.
DEFAULT_SERVICE_TIMEOUT_S = 10.0
#: Largest run id: ROS integer parameters are int64, so ids are drawn from 63 bits.
MAX_RUN_ID = 2 ** 63 - 1
#: ``hlwnet run --mode``: the simulator waits for every node, or it follows the wall clock.
MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class RunParams:
    """What every node knows about the run (the ``hlwnet run`` flags)."""

    scenario: Scenario
    policy: str
    interval_s: Optional[float]
    n_ues: int
    speed_mps: float
    mobility: str
    duration_s: float
    seed: int
    condition_info: str
    runtime_lag: str
    policy_options: dict = field(default_factory=dict)
    step_timeout_s: float = DEFAULT_STEP_TIMEOUT_S
    service_timeout_s: float = DEFAULT_SERVICE_TIMEOUT_S
    expect_recorder: bool = True
    expect_visualizer: bool = False
    """room_sim holds step 0 for the visualizer's throughput reader (markers on)."""
    mode: str = 'lockstep'
    rtf: float = 1.0
    """Realtime: target real-time factor (sim seconds per wall second)."""
    signalling_delay_s: float = 0.0
    """Emulated backhaul delay of a handover admission (:mod:`.signalling_delay`)."""
    signalling_jitter_s: float = 0.0
    run_id: int = 0
    """This run's id, in every message (:mod:`.sender_checks`; 0 = started without one)."""
    allow_writers: tuple = ()
    """Nodes outside the graph whose samples the checks take (``hlwnet run --allow-writer``)."""

    @property
    def realtime(self) -> bool:
        """Whether the run is paced by the wall clock (``mode = realtime``)."""
        return self.mode == 'realtime'

    @property
    def n_aps(self) -> int:
        """Number of APs of the scenario."""
        return self.scenario.n_aps

    @property
    def step_s(self) -> float:
        """Simulation step, seconds."""
        return self.scenario.step_s

    @property
    def n_steps(self) -> int:
        """Steps of the run (as :attr:`RunConfig.n_steps`)."""
        return int(round_steps(self.duration_s, self.step_s))

    @property
    def interval_steps(self) -> Optional[int]:
        """The network-centric interval in steps (as :attr:`RunConfig.interval_steps`)."""
        if self.interval_s is None:
            return None
        return max(1, int(round_steps(self.interval_s, self.step_s)))

    def run_config(self):
        """The validated :class:`~hlwnet_ros.engine.run_config.RunConfig` (imports the policy)."""
        from hlwnet_ros.engine.run_config import RunConfig
        return RunConfig(policy=self.policy, interval_s=self.interval_s, ues=self.n_ues,
                         speed_mps=self.speed_mps, mobility=self.mobility,
                         duration_s=self.duration_s, seed=self.seed, trials=1,
                         condition_info=self.condition_info, runtime_lag=self.runtime_lag,
                         scenario=self.scenario, policy_options=dict(self.policy_options))


def parse_items(text: str, what: str) -> list:
    """``'a=1; b=2'`` -> ``['a=1', 'b=2']`` (ConfigError for an item without ``=``)."""
    items = [item.strip() for item in text.split(';') if item.strip()]
    for item in items:
        if '=' not in item:
            raise ConfigError(f'parameter {what}: expected KEY=VALUE items separated by ";", '
                              f'got {item!r}')
    return items


def join_items(items) -> str:
    """Inverse of :func:`parse_items`."""
    return '; '.join(items or ())


# validators whose bounds and choices reach the parameters' ROS descriptors
_choice, _in_range, _positive = one_of, in_range, positive


def _policy_name(v):
    from hlwnet_ros.policies.registry import POLICIES
    return None if v in POLICIES else f'must be one of {", ".join(sorted(POLICIES))}'


#: (name, default, description, validator) of every shared parameter.
PARAMETERS = (
    ('scenario', 'ji2024', 'scenario preset or YAML file', None),
    ('scenario_set', '', 'scenario overrides FIELD=VALUE; FIELD=VALUE', None),
    ('policy', 'ms-atcnn', 'load-balancing policy (hlwnet policies)', _policy_name),
    ('interval_s', 0.0, 'network-centric update interval, s (0 = user-centric policy)',
     _in_range(0.0, MAX_DURATION_S)),
    ('n_ues', DEFAULT_UES, f'number of UEs, 1..{MAX_UES}', _in_range(1, MAX_UES)),
    ('speed_mps', 1.0, f'average UE speed in (0, {MAX_SPEED_MPS:g}] m/s',
     _in_range(0.0, MAX_SPEED_MPS, lo_open=True)),
    ('mobility', 'rwp', 'mobility model: rwp, gauss-markov, random-walk', None),
    ('duration_s', 10.0, 'simulated time, s', _in_range(0.0, MAX_DURATION_S, lo_open=True)),
    ('seed', 0, 'trial seed', _in_range(0, 2 ** 62)),
    ('condition_info', 'oracle', 'oracle | last-reported', _choice(CONDITION_INFO)),
    ('runtime_lag', 'ideal', 'ideal | measured | ji2024', _choice(RUNTIME_LAG)),
    ('policy_options', '', 'policy options KEY=VALUE; KEY=VALUE', None),
    ('step_timeout_s', DEFAULT_STEP_TIMEOUT_S,
     'seconds a lockstep phase waits for a node before declaring it lost', _positive),
    ('service_timeout_s', DEFAULT_SERVICE_TIMEOUT_S,
     'seconds a service call may take before it is given up', _positive),
    ('expect_recorder', True, 'wait for metrics_recorder before the first step', None),
    ('expect_visualizer', False, 'wait for the visualizer before the first step', None),
    ('mode', 'lockstep', 'lockstep (wait for every node) | realtime (the wall clock paces)',
     _choice(MODES)),
    ('rtf', 1.0, 'realtime: target real-time factor, sim s per wall s', _positive),
    ('signalling_delay_s', 0.0, 'emulated backhaul delay of a handover admission, s',
     _in_range(0.0, 60.0)),
    ('signalling_jitter_s', 0.0, 'jitter of that delay (uniform +/-), s; <= the delay',
     _in_range(0.0, 60.0)),
    ('run_id', 0, "this run's id (hlwnet run draws one at random); samples of another run "
     'are dropped', _in_range(0, MAX_RUN_ID)),
    ('allow_writers', '', 'node names outside the graph that may write its topics '
     '(hlwnet run --allow-writer), separated by ";"', None),
)


def declare_run_params(node) -> RunParams:
    """Declare the shared parameters on ``node`` and return them validated.

    Raises:
        ConfigError: a parameter has the wrong type or is out of range (the message names
            the node and the parameter), or the scenario / policy options are malformed.
    """
    values = {name: node.declare_parameter(name, default, description, check).value
              for name, default, description, check in PARAMETERS}
    from hlwnet_ros.nodes.signalling_delay import check_delay
    check_delay(values['signalling_delay_s'], values['signalling_jitter_s'],
                'parameters signalling_delay_s / signalling_jitter_s')
    if values['mode'] == 'realtime' and values['runtime_lag'] != 'ideal':
        raise ConfigError(f"parameter runtime_lag = {values['runtime_lag']!r}: in realtime mode "
                          'the runtime delays a decision for real; use ideal')
    from hlwnet_ros.cli.simulate import parse_options
    scenario = load_scenario(values['scenario'],
                             parse_items(values['scenario_set'], 'scenario_set'))
    options = parse_options(parse_items(values['policy_options'], 'policy_options'))
    return RunParams(
        scenario=scenario, policy=values['policy'],
        interval_s=values['interval_s'] or None, n_ues=values['n_ues'],
        speed_mps=values['speed_mps'], mobility=values['mobility'],
        duration_s=values['duration_s'], seed=values['seed'],
        condition_info=values['condition_info'], runtime_lag=values['runtime_lag'],
        policy_options=options, step_timeout_s=values['step_timeout_s'],
        service_timeout_s=values['service_timeout_s'],
        expect_recorder=values['expect_recorder'],
        expect_visualizer=values['expect_visualizer'], mode=values['mode'], rtf=values['rtf'],
        signalling_delay_s=values['signalling_delay_s'],
        signalling_jitter_s=values['signalling_jitter_s'], run_id=values['run_id'],
        allow_writers=tuple(n.strip() for n in values['allow_writers'].split(';')
                            if n.strip()))


def new_run_id() -> int:
    """A random, non-zero run id (63 bits: it must fit an int64 parameter)."""
    import secrets
    return secrets.randbelow(MAX_RUN_ID) + 1


def params_from_config(cfg, **extra) -> dict:
    """The shared parameters of a :class:`RunConfig`, as a ``{name: value}`` mapping.

    ``extra`` adds or replaces entries (``step_timeout_s``, ``expect_recorder``, ...). The
    scenario is passed as its preset name plus overrides of every field that differs.
    """
    from hlwnet_ros.scenario import PRESETS
    base = PRESETS.get(cfg.scenario.name, PRESETS['ji2024'])
    changed = [f'{k}={_yaml_scalar(v)}' for k, v in cfg.scenario.to_dict().items()
               if getattr(base, k) != v]
    options = [f'{k}={_yaml_scalar(v)}' for k, v in sorted(cfg.policy_options.items())]
    out = {'scenario': base.name, 'scenario_set': join_items(changed), 'policy': cfg.policy,
           'interval_s': float(cfg.interval_s or 0.0), 'n_ues': cfg.ues,
           'speed_mps': float(cfg.speed_mps), 'mobility': cfg.mobility,
           'duration_s': float(cfg.duration_s), 'seed': cfg.seed,
           'condition_info': cfg.condition_info, 'runtime_lag': cfg.runtime_lag,
           'policy_options': join_items(options)}
    out.update(extra)
    return out


def _yaml_scalar(value) -> str:
    """``value`` as text that ``yaml.safe_load`` reads back as the same value."""
    if isinstance(value, float) and not isinstance(value, bool):
        text = repr(value)
        # YAML 1.1 reads 1e-21 as a string: it wants a dot in the mantissa.
        return text.replace('e', '.0e') if 'e' in text and '.' not in text else text
    return str(value)
