"""``main()`` helper for node executables: build, spin, and exit with the right code.

``run_node(factory)`` creates the node(s) and spins until Ctrl-C or SIGTERM (``ros2
launch`` sends SIGINT, then SIGTERM). A :class:`~hlwnet_ros.errors.HlwnetError` such as a
bad parameter prints ``<node>: error: <message>`` and returns its exit code (2 for
configuration errors), so ``--ros-args -p ue_id:=-4`` fails cleanly instead of with a
traceback.
"""

import signal
import sys

from hlwnet_ros.errors import HlwnetError

EXIT_OK = 0


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def run_node(factory, *, name='node') -> int:
    """Run ``factory()`` (a node, or a list of nodes sharing the loop) until stopped.

    Returns:
        The process exit code: 0 after a normal stop, else the error's ``exit_code``.
    """
    import hlwnet_ros.middleware as mw
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        nodes = factory()
        first = nodes[0] if isinstance(nodes, (list, tuple)) else nodes
        mw.spin(first)
        return EXIT_OK
    except HlwnetError as err:
        print(f'{name}: error: {err}', file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        return EXIT_OK
    finally:
        signal.signal(signal.SIGTERM, previous)
        mw.shutdown()
