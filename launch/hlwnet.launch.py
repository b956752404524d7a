"""ROS 2 launch file of the hlwnet node graph (the arguments of ``hlwnet run``).

    ros2 launch hlwnet_ros hlwnet.launch.py n_ues:=20 policy:=ms-atcnn speed_mps:=5.0 \\
        duration_s:=10.0 seed:=1 output_dir:=/tmp/hlwnet_run

Starts room_sim, one access_point per AP, one ue_agent per UE, lb_controller for
network-centric policies decided centrally (gt) and metrics_recorder, every node with
``use_sim_time:=true`` and the same shared parameters (``params_file`` adds a params file
first, e.g. ``config/hlwnet_params.yaml``). The launch ends when the recorder has written
``<output_dir>/summary.json``. Unlike ``hlwnet run`` it does not wait for discovery
itself: room_sim holds step 0 until every endpoint is matched.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, \
    RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = 'hlwnet_ros'

#: name -> (default, description); the shared run parameters of hlwnet_ros.nodes.run_params.
ARGUMENTS = {
    'scenario': ('ji2024', 'scenario preset or YAML file'),
    'scenario_set': ('', 'scenario overrides FIELD=VALUE; FIELD=VALUE'),
    'policy': ('ms-atcnn', 'load-balancing policy'),
    'interval_s': ('0.0', 'network-centric update interval, s (0 for user-centric)'),
    'n_ues': ('20', 'number of UEs'),
    'speed_mps': ('1.0', 'average UE speed, m/s'),
    'mobility': ('rwp', 'rwp | gauss-markov | random-walk'),
    'duration_s': ('10.0', 'simulated time, s'),
    'seed': ('0', 'trial seed'),
    'condition_info': ('oracle', 'oracle | last-reported'),
    'runtime_lag': ('ideal', 'ideal | measured | ji2024'),
    'policy_options': ('', 'policy options KEY=VALUE; KEY=VALUE'),
    'step_timeout_s': ('30.0', 'seconds before a silent node is declared lost'),
    'mode': ('lockstep', 'lockstep (wait for every node) | realtime (the wall clock paces)'),
    'rtf': ('1.0', 'realtime: target real-time factor, sim s per wall s'),
    'signalling_delay_s': ('0.0', 'emulated backhaul delay of a handover admission, s'),
    'signalling_jitter_s': ('0.0', 'uniform jitter of that delay, +- s'),
    'output_dir': ('', 'folder for summary.json and room_sim.json'),
    'run_id': ('0', 'the run id in every message (0: one drawn at random for this launch)'),
    'allow_writers': ('', 'node names outside the graph that may write its topics, '
                      'separated by ";" (a replay: hlwnet_replay)'),
}
#: Parameters passed as numbers (ROS parameters are typed).
FLOATS = {'interval_s', 'speed_mps', 'duration_s', 'step_timeout_s', 'rtf',
          'signalling_delay_s', 'signalling_jitter_s'}
INTS = {'n_ues', 'seed', 'run_id'}


def _shared(context) -> dict:
    values = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    for name in FLOATS:
        values[name] = float(values[name])
    for name in INTS:
        values[name] = int(values[name])
    # lockstep nodes follow room_sim's /clock; in realtime every node runs on the wall clock
    values['use_sim_time'] = values['mode'] == 'lockstep'
    if not values['run_id']:  # one id for every node of this launch: they drop all others
        from hlwnet_ros.nodes.run_params import new_run_id
        values['run_id'] = new_run_id()
    return values


def _nodes(context, *args, **kwargs):
    from hlwnet_ros.nodes.deciders import uses_controller
    from hlwnet_ros.nodes.run_params import parse_items
    from hlwnet_ros.scenario import load_scenario
    shared = _shared(context)
    n_aps = load_scenario(shared['scenario'],
                          parse_items(shared['scenario_set'], 'scenario_set')).n_aps
    params_file = LaunchConfiguration('params_file').perform(context)
    base = ([params_file] if params_file else []) + [shared]

    def node(executable, name, **own):
        return Node(package=PACKAGE, executable=executable, name=name, output='log',
                    parameters=base + ([own] if own else []))
    nodes = [node('room_sim', 'room_sim')]
    nodes += [node('access_point', f'ap_{a}', ap_id=a) for a in range(n_aps)]
    nodes += [node('ue_agent', f'ue_{k}', ue_id=k) for k in range(shared['n_ues'])]
    if uses_controller(shared['policy']):
        nodes.append(node('lb_controller', 'lb_controller'))
    recorder = node('metrics_recorder', 'metrics_recorder')
    nodes.append(recorder)
    nodes.append(RegisterEventHandler(OnProcessExit(
        target_action=recorder, on_exit=[EmitEvent(event=Shutdown(reason='run recorded'))])))
    return nodes


def generate_launch_description():
    """The launch description: the arguments, then every node (built at launch time)."""
    args = [DeclareLaunchArgument(name, default_value=default, description=text)
            for name, (default, text) in ARGUMENTS.items()]
    args.append(DeclareLaunchArgument('params_file', default_value='',
                                      description='a ROS 2 params file applied first'))
    return LaunchDescription(args + [OpaqueFunction(function=_nodes)])
