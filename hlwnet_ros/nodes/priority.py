"""Scheduling priority of a node process in realtime mode (its nice value).

On a small host the nodes of a realtime run share two cores, so who runs first decides
whose deadlines slip: room_sim paces every step and asks for a higher priority; the
recorder only writes the bag (reliable, keep-all: it loses nothing by running later) and
takes a lower one, which leaves the cores to the signalling path.
"""

import os

SIMULATOR_NICE = -10
"""Nice value room_sim asks for in realtime (raising a priority needs the privilege)."""
AP_NICE = -5
"""Nice value of an access point in realtime (it serves the handover legs)."""
RECORDER_NICE = 10
"""Nice value of the recorder in realtime (lowering a priority needs none)."""


_asked = []
"""Nice values the nodes of this process asked for (a composed process keeps the highest
priority any of its nodes needs: room_sim's, not an AP's)."""


def set_nice(value: int):
    """Set the nice value of every thread of this process; the error text, or ``None``.

    On Linux a nice value belongs to a thread, and DDS's receive threads (which deliver
    what the node waits for) exist by the time a node is made, so each is set. A value
    above (a lower priority than) one already asked for in this process is not applied.
    """
    if _asked and value >= min(_asked):
        return None
    _asked.append(value)
    try:
        tasks = [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        tasks = [0]
    try:
        for tid in tasks:
            os.setpriority(os.PRIO_PROCESS, tid, value)
    except (OSError, AttributeError) as exc:
        return str(exc)
    return None
