"""``--compose``: every node of the graph in one process, as a ROS 2 component container.

One participant and one single-threaded loop serve the simulator, the APs, the UE agents,
the controller and the recorder; the lockstep protocol and the messages are exactly those
of the multi-process graph (they still go through DDS, within the process). Start-up costs
one interpreter instead of ~70, which is what lets large graphs run on two cores.

Run: ``python -m hlwnet_ros.graph.compose [--no-recorder] --ros-args --params-file
run.yaml`` (``hlwnet run --compose`` does this; in realtime it starts the recorder as a
process of its own beside the container, as ``ros2 bag record`` would be, so the bag's
writing does not share the loop that paces the steps).
"""

import sys

from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.process import run_nodes


def node_argv(base, name, **params) -> list:
    """``base`` plus a ROS section naming the node ``name`` with ``params`` (``-p k:=v``)."""
    out = list(base) + ['--ros-args', '-r', f'__node:={name}']
    for key, value in params.items():
        out += ['-p', f'{key}:={value}']
    return out


def build_nodes(argv, recorder=True) -> list:
    """Every node of the run described by ``argv``'s ROS arguments (room_sim first)."""
    from hlwnet_ros.middleware.backend import rebind_stale_nodes
    rebind_stale_nodes()  # node classes made under another backend, earlier in this process
    from hlwnet_ros.nodes.access_point import AccessPoint
    from hlwnet_ros.nodes.deciders import uses_controller
    from hlwnet_ros.nodes.room_sim import RoomSim
    from hlwnet_ros.nodes.ue_agent import UeAgent
    sim = RoomSim(node_argv(argv, topics.SIM_NODE))
    params = sim.params
    nodes = [sim]
    nodes += [AccessPoint(node_argv(argv, topics.ap_node(a), ap_id=a))
              for a in range(params.n_aps)]
    nodes += [UeAgent(node_argv(argv, topics.ue_node(k), ue_id=k))
              for k in range(params.n_ues)]
    if uses_controller(params.policy):
        from hlwnet_ros.nodes.lb_controller import LbController
        nodes.append(LbController(node_argv(argv, topics.CONTROLLER_NODE)))
    if recorder:
        from hlwnet_ros.nodes.metrics_recorder import MetricsRecorder
        nodes.append(MetricsRecorder(node_argv(argv, topics.RECORDER_NODE)))
    if recorder and params.expect_visualizer:  # else it runs beside, as the recorder does
        from hlwnet_ros.nodes.visualizer import Visualizer
        nodes.append(Visualizer(node_argv(argv, topics.VISUALIZER_NODE)))
    return nodes


NO_RECORDER = '--no-recorder'
"""Flag (before ``--ros-args``): leave the recorder (and the visualizer) out; they run as
processes of their own (``hlwnet run --compose --mode realtime`` does this)."""


def main(argv=None) -> int:
    """Entry point (``hlwnet_compose``); returns the exit code (2 for a bad parameter)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if NO_RECORDER in argv[:argv.index('--ros-args') if '--ros-args' in argv else len(argv)]:
        argv.remove(NO_RECORDER)
        return run_nodes(lambda: build_nodes(argv, recorder=False), name='hlwnet_compose')
    return run_nodes(lambda: build_nodes(argv), name='hlwnet_compose')


if __name__ == '__main__':
    sys.exit(main())
