"""Scheduling priority of a node process in realtime mode.

On a small host the nodes of a realtime run share two cores, so who runs first decides
whose deadlines slip: room_sim paces every step and asks for a higher priority; the
recorder only writes the bag (reliable, keep-all: it loses nothing by running later) and
takes a lower one, which leaves the cores to the signalling path.

The handover legs are the one place where a nice value is not enough. Every reply of a ROS 2
service reaches every client of it, so each reply wakes the receive thread of every agent,
and on two cores the agent that asked waits its turn among 20 others (a nice value only
weighs shares; it does not let a thread go first). So the threads that carry a leg (the
node's main thread and DDS's receive thread) run under ``SCHED_FIFO``: an AP's from the
first step on, an agent's only while one of its calls is out (:class:`CallBoost`). Measured
with one server and 20 client processes calling every 0.3 s on this 2-core VM: call round
trip p50 1.23-1.27 ms -> 0.69-0.71 ms (reply leg 0.77 -> 0.32 ms; a nice value of -5 while
waiting gave 0.95 ms). All of it is skipped where the OS does not allow it (it is logged).
A process that hosts several nodes (a composed graph) takes room_sim's priority only: its
APs and agents leave the shared threads alone (:func:`alone`).
"""

import os

SIMULATOR_NICE = -10
"""Nice value room_sim asks for in realtime (raising a priority needs the privilege)."""
AP_NICE = -5
"""Nice value of an access point in realtime (it serves the handover legs)."""
RECORDER_NICE = 10
"""Nice value of the recorder in realtime (lowering a priority needs none)."""
SIMULATOR_FIFO_PRIORITY = 20
"""``SCHED_FIFO`` priority of room_sim's threads in realtime (above the APs')."""
AP_FIFO_PRIORITY = 10
"""``SCHED_FIFO`` priority (1-99) of an AP's signalling threads in realtime."""
CALL_FIFO_PRIORITY = 5
"""``SCHED_FIFO`` priority of an agent's signalling threads while its call is out (below
the APs', which serve the legs)."""


_asked = []
"""Nice values the nodes of this process asked for (a composed process keeps the highest
priority any of its nodes needs: room_sim's, not an AP's)."""


def alone() -> bool:
    """Whether at most one node of this process has asked for a priority (its own process).

    A composed graph's nodes all ask (room_sim, every AP, the recorder).
    """
    return len(_asked) <= 1


def signalling_threads() -> list:
    """Thread ids that carry a handover leg: the main thread and DDS's receive thread(s).

    Cyclone DDS names its receive threads ``recv`` (``recvUC``/``recvMC`` with several).
    """
    tids = [os.getpid()]
    try:
        for task in os.listdir('/proc/self/task'):
            with open(f'/proc/self/task/{task}/comm') as f:
                if f.read().startswith('recv'):
                    tids.append(int(task))
    except OSError:
        pass
    return tids


def set_fifo(tids, priority: int):
    """``SCHED_FIFO`` at ``priority`` for ``tids`` (0: back to ``SCHED_OTHER``); error or None.

    The nice value of a thread is kept: it applies again under ``SCHED_OTHER``. Threads and
    processes started from a ``SCHED_FIFO`` thread start under ``SCHED_OTHER``
    (``SCHED_RESET_ON_FORK``): only the threads chosen here go first.
    """
    policy = (os.SCHED_FIFO | os.SCHED_RESET_ON_FORK) if priority else os.SCHED_OTHER
    try:
        for tid in tids:
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
    except ProcessLookupError:
        return None  # a thread ended meanwhile (the rest is set)
    except (OSError, AttributeError) as exc:
        return str(exc)
    return None


def set_nice(value: int):
    """Set the nice value of every thread of this process; the error text, or ``None``.

    On Linux a nice value belongs to a thread, and DDS's receive threads (which deliver
    what the node waits for) exist by the time a node is made, so each is set. A value
    above (a lower priority than) one already asked for in this process is not applied.
    """
    first = not _asked or value < min(_asked)
    _asked.append(value)
    if not first:
        return None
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


class CallBoost:
    """An agent's signalling threads under ``SCHED_FIFO`` while one of its calls is out.

    See the module docstring: without it, the agent that asked waits for its reply behind
    the receive threads of every other client. It does nothing in a process where several
    nodes asked for a priority (a composed graph) and stops trying once the OS refuses.
    """

    def __init__(self, priority: int = CALL_FIFO_PRIORITY):
        self.priority = priority
        self.error = None
        """Why the boost was given up (``None`` while it works)."""
        self._tids = None
        self._up = False

    def set(self, busy: bool) -> None:
        """Raise the threads' priority (``busy``) or restore it."""
        if busy == self._up or self.error is not None or not alone():
            return
        if self._tids is None:  # DDS's threads all exist once the node has its endpoints
            self._tids = signalling_threads()
        self.error = set_fifo(self._tids, self.priority if busy else 0)
        self._up = busy and self.error is None
