"""The loop of a node process: spin, let every node check its deadlines, stop when done.

Like :func:`hlwnet_ros.middleware.entry.run_node`, plus two things lockstep nodes need:
after every spin each node's ``tick()`` runs (barrier and service timeouts are wall-clock
deadlines, and nodes run on sim time, whose timers do not advance while the graph waits),
and a node that finishes its part (room_sim after the last step, the recorder after
writing the summary) sets ``exit_code``, which ends the process once every node that
``finishes`` has done so. Others spin until Ctrl-C / SIGTERM (``ros2 launch`` stops them).
"""

import gc
import signal
import sys
import time
import traceback

from hlwnet_ros.errors import HlwnetError

EXIT_OK = 0
EXIT_FAILED = 1
SPIN_S = 0.25
"""Longest wait for work before the nodes' ``tick`` runs again, seconds. Ticks only check
wall-clock deadlines of seconds (barrier and service timeouts); every idle wake-up costs a
process ~0.1 ms of CPU on a shared 2-core host, which is ~10 % of a 69-process lockstep run
at 0.05 s (wall timers, e.g. realtime pacing, wake the loop on time regardless)."""


TICK_EVERY_S = 0.002
"""Several nodes in one process: the shortest time between two rounds of ``tick``, s.
rclpy's executors run one callback per ``spin_once``; a tick of all 119 nodes of a composed
100-UE graph after each one took most of the process's time (py-spy). In lockstep the
callbacks drive every step (ticks only check deadlines of seconds); realtime ticks start a
UE's update (:mod:`.ue_realtime`), which this delays by at most 2 ms of a 10 ms step, while
ticking after every callback took 45 % of a composed 50-UE realtime graph (py-spy)."""


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


_stop_requested = []
"""Non-empty once SIGINT asked this process to stop (:func:`_request_stop`)."""


def _request_stop(signum, frame):
    """SIGINT: stop once the running callback returns; a second SIGINT interrupts at once.

    Raised from the handler, the ``KeyboardInterrupt`` lands inside whichever callback runs
    when the wait returns, and rclpy's EventsExecutor (C++) logged it as ``[FATAL] Exception
    in 'timers' callback`` in every node's log at the end of each run. SIGTERM (the
    orchestrator's second step) still raises.
    """
    if _stop_requested:
        raise KeyboardInterrupt
    _stop_requested.append(signum)


def _exit_code(nodes):
    """The process exit code once every finishing node is done, else ``None``."""
    finishing = [n for n in nodes if getattr(n, 'finishes', False)]
    if not finishing or any(n.exit_code is None for n in finishing):
        return None
    return max(n.exit_code for n in finishing)


def spin_nodes(nodes, *, until_done=True) -> int:
    """Spin ``nodes`` (sharing one process) until they finish or the process is stopped."""
    import hlwnet_ros.middleware as mw
    spin_once = mw.spin_once  # looked up once: each lookup reads the environment (py-spy: 3 %)
    first = nodes[0]
    every = 0.0 if len(nodes) == 1 else TICK_EVERY_S
    ticks = [t for t in (getattr(n, 'tick', None) for n in nodes) if t is not None]
    ticked = 0.0
    wait = SPIN_S
    while not _stop_requested:
        spin_once(first, timeout_sec=wait)
        now = time.monotonic()
        if now - ticked < every:  # no round yet, but no long wait before it either
            wait = every - (now - ticked)  # (room_sim closes a phase in its tick)
            continue
        ticked, wait = now, SPIN_S
        for tick in ticks:
            tick()
        code = _exit_code(nodes) if until_done else None
        if code is not None:
            return code
    return EXIT_OK


def run_nodes(factory, *, name='node') -> int:
    """Build the nodes with ``factory()`` (one node or a list), spin them, return the exit code.

    A :class:`~hlwnet_ros.errors.HlwnetError` (a bad parameter: exit 2) prints
    ``<name>: error: <message>``; any other exception prints its traceback (exit 1).
    """
    import hlwnet_ros.middleware as mw
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    previous_int = signal.signal(signal.SIGINT, _request_stop)
    _stop_requested.clear()
    try:
        nodes = factory()
        nodes = list(nodes) if isinstance(nodes, (list, tuple)) else [nodes]
        # what start-up made lives as long as the process: keep it out of the cyclic
        # collector's full passes (tens of ms in a composed graph, a missed realtime step)
        gc.collect()
        gc.freeze()
        return spin_nodes(nodes)
    except HlwnetError as err:
        print(f'{name}: error: {err}', file=sys.stderr, flush=True)
        return err.exit_code
    except KeyboardInterrupt:
        return EXIT_OK
    except Exception:  # noqa: BLE001 - a node bug: say where, exit non-zero
        traceback.print_exc()
        return EXIT_FAILED
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)
        mw.shutdown()


def main_for(node_class, name):
    """A console-script ``main(argv=None)`` running one ``node_class(argv)`` node."""
    def main(argv=None) -> int:
        argv = sys.argv[1:] if argv is None else list(argv)
        return run_nodes(lambda: node_class(argv), name=name)
    main.__doc__ = f'Entry point of ``{name}``; returns the exit code (2 for a bad parameter).'
    return main
