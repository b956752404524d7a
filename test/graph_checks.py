"""Helpers shared by the node-graph tests: reading a bag with rosbags, killing a node."""

from pathlib import Path

from hlwnet_ros.nodes import topics


def open_with_rosbags(folder) -> int:
    """Decode every message of the bag with rosbags; return the count.

    rosbags' Reader and typestore, not AnyReader, which refuses bags with service events
    (:mod:`hlwnet_ros.bags.foreign_readers`).
    """
    from hlwnet_ros.bags.foreign_readers import rosbags_messages
    return sum(1 for _ in rosbags_messages(Path(folder)))


def kill_at_step(state, name, step, sig, flag=None):
    """An ``on_discovered`` hook: send ``sig`` to process ``name`` when ``step`` is served.

    ``state['procs']`` must hold the run's processes (``adjust_processes``); once the signal
    is sent, ``state[flag]`` (default: ``name``) is True.
    """
    flag = name if flag is None else flag

    def arm(probe):
        reg = probe.context.registry

        def on_step(msg):
            if msg.step == step and flag not in state:
                state[flag] = True
                next(p for p in state['procs'] if p.name == name).signal(sig)
        probe.create_subscription(reg.message_class(topics.TYPES[topics.THROUGHPUT]),
                                  topics.THROUGHPUT, on_step, topics.RECORDER_QOS)
    return arm
