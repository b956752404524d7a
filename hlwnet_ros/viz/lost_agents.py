"""Which UE agents have gone silent, by the rule room_sim declares them lost by.

room_sim declares a node lost when it misses a phase for ``step_timeout_s`` and goes on
without it. From outside the barrier the same shows as: the agent's last ``StepDone`` is
older than ``step_timeout_s`` (wall clock) *and* the simulator has served steps past the
one after it (so a graph that is merely waiting for someone else loses nobody). Once lost,
always lost (room_sim never takes a node back).
"""

import numpy as np


class LostAgents:
    """Tracks the UE agents' ``StepDone`` reports.

    Args:
        n_ues: UEs of the run.
        timeout_s: room_sim's ``step_timeout_s``.
        now: wall-clock time of the start (seconds; the agents count as heard then).
    """

    def __init__(self, n_ues: int, timeout_s: float, now: float):
        self.timeout_s = float(timeout_s)
        self.heard_at = np.full(n_ues, float(now))
        self.last_step = np.full(n_ues, -1, dtype=np.int64)
        self.served_step = -1
        self._lost = set()

    def heard(self, ue: int, step: int, now: float) -> None:
        """UE ``ue``'s agent reported step ``step``."""
        if 0 <= ue < len(self.heard_at):
            self.heard_at[ue] = now
            self.last_step[ue] = max(self.last_step[ue], step)

    def served(self, step: int) -> None:
        """The simulator served ``step`` (its throughput arrived)."""
        self.served_step = max(self.served_step, int(step))

    def lost(self, now: float) -> frozenset:
        """The UEs whose agent is lost by now."""
        silent = (now - self.heard_at > self.timeout_s) & \
            (self.served_step > self.last_step + 1)
        self._lost.update(int(k) for k in np.flatnonzero(silent))
        return frozenset(self._lost)
