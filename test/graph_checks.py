"""Helpers shared by the node-graph tests: reading and checking a bag, killing a node."""

from pathlib import Path

from hlwnet_ros.nodes import topics


def open_with_rosbags(folder) -> int:
    """Decode every message of the bag with rosbags; return the count.

    rosbags' Reader and typestore, not AnyReader, which refuses bags with service events
    (:mod:`hlwnet_ros.bags.foreign_readers`).
    """
    from hlwnet_ros.bags.foreign_readers import rosbags_messages
    return sum(1 for _ in rosbags_messages(Path(folder)))


def bag_problems(folder, n_steps, step_s) -> list:
    """What a complete lockstep bag lacks: one ``/clock`` per step, the final Metrics, calls.

    ``/clock``: exactly ``n_steps`` messages holding 0, step_s, 2 step_s, ... in order;
    ``/hlwnet/metrics``: the last one ``is_final`` at the last step; every
    ``<service>/_service_event`` topic: the four events of each call, in equal numbers,
    and at least one call in the run (the initial associations).
    """
    from hlwnet_ros.bags.reader import BagReader
    from hlwnet_ros.middleware.clock import from_msg
    out = []
    step_ns = int(round(step_s * 1e9))
    with BagReader(folder) as bag:
        clocks = [from_msg(m.clock) for _, _, m in bag.messages([topics.CLOCK])]
        if clocks != [k * step_ns for k in range(n_steps)]:
            steps = sorted({c // step_ns for c in clocks})
            out.append(f'/clock: {len(clocks)} messages for {n_steps} steps, '
                       f'missing {sorted(set(range(n_steps)) - set(steps))[:10]}')
        metrics = [m for _, _, m in bag.messages([topics.METRICS])]
        if not metrics or not metrics[-1].is_final or metrics[-1].step != n_steps - 1:
            last = metrics[-1] if metrics else None
            out.append(f'/hlwnet/metrics: last is {last and (last.step, last.is_final)}, '
                       f'not the final one of step {n_steps - 1}')
        events = [t for t in bag.topic_types() if t.endswith('/_service_event')]
        calls = 0
        for topic in events:
            kinds = [0, 0, 0, 0]
            for _, _, event in bag.messages([topic]):
                kinds[int(event.info.event_type)] += 1
            if len(set(kinds)) != 1:
                out.append(f'{topic}: events by type {kinds}')
            calls += kinds[0]
        if not calls:
            out.append(f'no service call recorded ({len(events)} event topics)')
    return out


def kill_at_step(state, name, step, sig, flag=None):
    """An ``on_discovered`` hook: send ``sig`` to process ``name`` once ``step`` is served.

    ``state['procs']`` must hold the run's processes (``adjust_processes``); once the signal
    is sent, ``state[flag]`` (default: ``name``) is True.
    """
    flag = name if flag is None else flag

    def arm(probe):
        from hlwnet_ros.middleware import get_message_type

        def on_step(msg):
            if msg.step >= step and flag not in state:  # its reader may match late
                state[flag] = True
                next(p for p in state['procs'] if p.name == name).signal(sig)
        probe.create_subscription(get_message_type(topics.TYPES[topics.THROUGHPUT]),
                                  topics.THROUGHPUT, on_step, topics.RECORDER_QOS)
    return arm
