"""room_sim's lockstep step: which reports each phase expects, and the decisions they carry.

The pure core of the ``room_sim`` node in lockstep mode (:mod:`hlwnet_ros.nodes.room_sim`):
the node turns each ``StepDone``, ``UeFeedback``, ``HostAssignment`` and ``ApState`` into a
:meth:`LockstepStep.report`, calls :meth:`~LockstepStep.poll` after every spin and
publishes what the answer says (``/hlwnet/ues_done`` when the UE phase closed, the step's
throughput when the AP phase closed). A step ``n`` goes through two phases:

``'ues'``
    every UE agent's ``('done', 'ue_k')``; with a controller its ``('done',
    'lb_controller')`` and, when some UE is due, its ``('assignment', 'lb_controller')``;
    each due UE's ``('feedback', 'ue_k')`` (a controlled agent echoes the assignment);
``'aps'``
    every AP's ``('ap_state', 'ap_a')``.

Between steps (before the first, while the node serves one, after the last) the phase is
``'idle'``. A phase waits in a :class:`~hlwnet_ros.nodes.barrier.PhaseBarrier`, which
declares lost the nodes it waited ``timeout_s`` for; later phases expect nothing from them.
The decisions are :class:`~hlwnet_ros.nodes.sim_runner.GraphDecision` objects in the order
the engine books them (by UE id). Unit-tested in ``test/test_lockstep_step.py``, also
against the engine's trial; the lockstep graph equals the engine on top of it.
"""

import numpy as np

from hlwnet_ros.nodes.barrier import PhaseBarrier
from hlwnet_ros.nodes.sim_runner import GraphDecision

IDLE, UES, APS = 'idle', 'ues', 'aps'
"""The phases of :class:`LockstepStep`."""

DONE, FEEDBACK, ASSIGNMENT, AP_STATE = 'done', 'feedback', 'assignment', 'ap_state'
"""The kinds of report (the first element of a barrier key)."""


def feedback_decision(ue_id: int, host_ap: int, next_interval_s: float, runtime_s: float,
                      effect_step: int) -> GraphDecision:
    """One UE's own decision (a ``UeFeedback``'s fields; interval and runtime in s)."""
    return GraphDecision(np.array([ue_id]), np.array([host_ap], dtype=np.int64),
                         np.array([next_interval_s]), float(runtime_s), int(effect_step))


def assignment_decision(n_ues: int, hosts, runtime_s: float,
                        effect_step: int) -> GraphDecision:
    """The controller's decision for every UE (a ``HostAssignment``'s fields; runtime in s)."""
    return GraphDecision(np.arange(n_ues), np.asarray(hosts, dtype=np.int64), None,
                         float(runtime_s), int(effect_step))


class LockstepStep:
    """The phases of room_sim's lockstep steps (see the module docstring).

    Args:
        ue_nodes: the UE agents' node names, index = UE id (``ue_0``, ...).
        ap_nodes: the access points' node names, index = AP id.
        controller: the controller's node name, or ``None`` when the UEs decide themselves.
        timeout_s: seconds a phase may wait before the nodes it waits for are lost.
    """

    def __init__(self, ue_nodes, ap_nodes, controller=None, timeout_s: float = 30.0):
        self.ue_nodes, self.ap_nodes = list(ue_nodes), list(ap_nodes)
        self.controller = controller
        self.barrier = PhaseBarrier(timeout_s)
        self.phase = IDLE
        self.decisions = []
        """The decisions of the step whose UE phase closed last."""
        self._ap_ids = {node: a for a, node in enumerate(self.ap_nodes)}

    @property
    def step(self):
        """The step of the open (or last) phase; ``None`` before the first."""
        return self.barrier.step

    def ue_keys(self, due) -> list:
        """What the UE phase of a step expects when the UEs ``due`` decide at it."""
        keys = [(DONE, node) for node in self.ue_nodes]
        if self.controller is not None:
            keys.append((DONE, self.controller))
            if len(due):
                keys.append((ASSIGNMENT, self.controller))
        return keys + [(FEEDBACK, self.ue_nodes[k]) for k in due]

    def ap_keys(self) -> list:
        """What the AP phase expects: every AP's state."""
        return [(AP_STATE, node) for node in self.ap_nodes]

    def begin(self, step: int, due) -> None:
        """Open the UE phase of ``step``; ``due``: the UE ids the schedule says decide."""
        self.barrier.open(step, self.ue_keys(due))
        self.phase = UES

    def report(self, step: int, kind: str, node: str, payload=None) -> bool:
        """A report of ``kind`` from ``node`` about ``step``; whether it counted."""
        return self.barrier.arrive(step, (kind, node), payload)

    def poll(self):
        """``(lost, closed)``: nodes just declared lost, and the phase just closed (or None).

        A phase open longer than ``timeout_s`` first declares lost the nodes it waits for.
        Closing the UE phase keeps its :attr:`decisions` and opens the AP phase; closing
        the AP phase leaves the core idle until the next :meth:`begin`.
        """
        if self.phase == IDLE:
            return [], None
        lost = self.barrier.declare_missing_lost() if self.barrier.expired() else []
        if not self.barrier.complete:
            return lost, None
        closed = self.phase
        if closed == UES:
            self.decisions = self.collect_decisions()
            self.barrier.open(self.barrier.step, self.ap_keys())
            self.phase = APS
        else:
            self.phase = IDLE
        return lost, closed

    def collect_decisions(self) -> list:
        """The decisions of the open phase's reports, in the order the engine books them.

        With a controller, its assignment (the agents' feedback only echoes it); otherwise
        each reporting UE's own decision, by UE id.
        """
        if self.controller is not None:
            return list(self.barrier.payloads(ASSIGNMENT).values())
        return sorted(self.barrier.payloads(FEEDBACK).values(), key=lambda d: int(d.ues[0]))

    def ap_states(self) -> dict:
        """``{ap_id: payload}`` of the AP states of the open (or just closed) AP phase."""
        return {self._ap_ids[node]: state
                for node, state in self.barrier.payloads(AP_STATE).items()}

    @property
    def lost(self) -> dict:
        """Node name -> the step at which it was declared lost."""
        return self.barrier.lost

    def is_lost(self, node: str) -> bool:
        """Whether ``node`` has been declared lost."""
        return self.barrier.is_lost(node)

    def lost_ues(self) -> list:
        """The UE ids whose agent has been declared lost."""
        return [k for k, node in enumerate(self.ue_nodes) if self.barrier.is_lost(node)]
