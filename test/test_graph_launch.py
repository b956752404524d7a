"""launch/hlwnet.launch.py, run against stand-ins of the ``launch`` / ``launch_ros`` API.

ROS 2 is not installable here; the stand-ins record what the file builds, which checks the
node set, names, executables and parameters a ``ros2 launch`` would start.
"""

import importlib.util
import sys
import types

import pytest


class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.launch_configurations[self.name]


@pytest.fixture
def launch_file(monkeypatch, repo_root):
    """The launch module, imported with stand-in ``launch`` packages."""
    mods = {name: types.ModuleType(name) for name in (
        'launch', 'launch.actions', 'launch.event_handlers', 'launch.events',
        'launch.substitutions', 'launch_ros', 'launch_ros.actions')}
    mods['launch'].LaunchDescription = _Recorded
    for name in ('DeclareLaunchArgument', 'EmitEvent', 'OpaqueFunction',
                 'RegisterEventHandler'):
        setattr(mods['launch.actions'], name, type(name, (_Recorded,), {}))
    mods['launch.event_handlers'].OnProcessExit = type('OnProcessExit', (_Recorded,), {})
    mods['launch.events'].Shutdown = type('Shutdown', (_Recorded,), {})
    mods['launch.substitutions'].LaunchConfiguration = _LaunchConfiguration
    mods['launch_ros.actions'].Node = type('Node', (_Recorded,), {})
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location('hlwnet_launch',
                                                  repo_root / 'launch' / 'hlwnet.launch.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _nodes(module, **args):
    desc = module.generate_launch_description()
    actions = desc.args[0]
    declared = {a.args[0]: a.kwargs['default_value'] for a in actions
                if type(a).__name__ == 'DeclareLaunchArgument'}
    context = types.SimpleNamespace(launch_configurations={**declared, **args})
    opaque = next(a for a in actions if type(a).__name__ == 'OpaqueFunction')
    return declared, opaque.kwargs['function'](context)


def test_arguments_match_the_shared_node_parameters(launch_file):
    """Every launch argument is a shared run parameter (same name and default)."""
    from hlwnet_ros.nodes.run_params import PARAMETERS
    declared, _ = _nodes(launch_file)
    defaults = {name: default for name, default, _, _ in PARAMETERS}
    for name, value in declared.items():
        if name in ('params_file', 'output_dir'):
            continue
        assert str(defaults[name]) == value or float(defaults[name]) == float(value), name


def test_gt_launch_starts_every_node_with_its_id(launch_file):
    _, actions = _nodes(launch_file, n_ues='3', policy='gt', interval_s='0.44',
                        params_file='/tmp/p.yaml')
    nodes = [a.kwargs for a in actions if type(a).__name__ == 'Node']
    names = [n['name'] for n in nodes]
    assert names == (['room_sim'] + [f'ap_{a}' for a in range(17)] + ['ue_0', 'ue_1', 'ue_2']
                     + ['lb_controller', 'metrics_recorder'])
    assert {n['executable'] for n in nodes} == {'room_sim', 'access_point', 'ue_agent',
                                                'lb_controller', 'metrics_recorder'}
    ue2 = nodes[names.index('ue_2')]['parameters']
    assert ue2[0] == '/tmp/p.yaml' and ue2[-1] == {'ue_id': 2}
    shared = ue2[1]
    assert shared['use_sim_time'] is True and shared['n_ues'] == 3
    assert shared['interval_s'] == 0.44 and shared['policy'] == 'gt'
    handler = next(a for a in actions if type(a).__name__ == 'RegisterEventHandler')
    assert handler.args[0].kwargs['target_action'].kwargs['name'] == 'metrics_recorder'


def test_user_centric_launch_has_no_controller(launch_file):
    _, actions = _nodes(launch_file, n_ues='2', scenario_set='lifi_grid=1')
    names = [a.kwargs['name'] for a in actions if type(a).__name__ == 'Node']
    assert names == ['room_sim', 'ap_0', 'ap_1', 'ue_0', 'ue_1', 'metrics_recorder']


def test_realtime_launch_runs_every_node_on_the_wall_clock(launch_file):
    _, actions = _nodes(launch_file, n_ues='1', mode='realtime', rtf='0.5',
                        signalling_delay_s='0.005', signalling_jitter_s='0.002')
    shared = [a.kwargs['parameters'][0] for a in actions if type(a).__name__ == 'Node']
    assert shared and all(s['use_sim_time'] is False for s in shared)
    assert shared[0]['mode'] == 'realtime' and shared[0]['rtf'] == 0.5
    assert shared[0]['signalling_delay_s'] == 0.005
    assert shared[0]['signalling_jitter_s'] == 0.002
