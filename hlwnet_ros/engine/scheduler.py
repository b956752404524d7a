"""Who decides when, and when each decision takes effect (update schedule + runtime lag).

Two schedules (``Policy.schedule``):

* ``'network'``: every UE decides together every ``interval_steps`` steps, starting at step 0
  (MODEL.md §8.4, GT/SSS/ATCNN at a fixed interval).
* ``'user'``: every UE decides at step 0; afterwards each UE is due again at
  ``n + round_steps(next_interval_s)`` (at least one step) after its decision at step ``n``
  (MODEL.md §8.3, MS-ATCNN).

Runtime lag: a decision made on the snapshot of step ``n`` with runtime ``delay_s`` takes
effect at step ``n + lag_steps(delay_s)``, i.e. the delay rounded *up* to whole steps
(the authors truncate; any positive runtime delays by at least one step here).
"""

import heapq
import math
from typing import List, Optional, Tuple

import numpy as np

#: Slack when converting seconds to steps, so 0.44 / 0.01 = 43.99999... is 44, not 43 or 45.
_STEP_EPS = 1e-9


def round_steps(seconds, step_s: float):
    """Seconds to whole steps, rounded half up (scalar or array)."""
    return np.floor(np.asarray(seconds, dtype=float) / step_s + 0.5 + _STEP_EPS).astype(np.int64)


def lag_steps(delay_s: float, step_s: float) -> int:
    """A decision's runtime in whole steps, rounded up (0 for a zero delay)."""
    if delay_s <= 0.0:
        return 0
    return max(0, math.ceil(delay_s / step_s - _STEP_EPS))


class Scheduler:
    """Update schedule and the queue of decisions waiting for their effect step.

    Args:
        schedule: ``'network'`` or ``'user'``.
        n_ues: number of UEs.
        step_s: simulation step, seconds.
        interval_steps: the network-centric interval in steps (required for ``'network'``).
    """

    def __init__(self, schedule: str, n_ues: int, step_s: float,
                 interval_steps: Optional[int] = None):
        if schedule not in ('network', 'user'):
            raise ValueError(f'unknown schedule {schedule!r}')
        if schedule == 'network' and (interval_steps is None or interval_steps < 1):
            raise ValueError('a network schedule needs interval_steps >= 1')
        self.schedule = schedule
        self.n_ues = n_ues
        self.step_s = step_s
        self.interval_steps = interval_steps
        self.next_due = np.zeros(n_ues, dtype=np.int64)
        """(N,) step at which each UE decides next (user schedule; network: all alike)."""
        self._all = np.arange(n_ues)
        self._none = np.zeros(0, dtype=np.int64)
        self._queue: List[tuple] = []
        self._submitted = 0

    def due(self, step: int) -> np.ndarray:
        """Indices of the UEs that decide at ``step`` (ascending)."""
        if self.schedule == 'network':
            return self._all if step % self.interval_steps == 0 else self._none
        return np.flatnonzero(self.next_due <= step)

    def reschedule(self, step: int, ues: np.ndarray,
                   next_interval_s: Optional[np.ndarray] = None) -> np.ndarray:
        """Book the next update of ``ues`` after their decision at ``step``.

        Args:
            step: the decision's step.
            ues: the UEs that decided.
            next_interval_s: (K,) each UE's next interval, seconds (user schedule only).

        Returns:
            (K,) the intervals actually used, in whole steps.
        """
        if self.schedule == 'network':
            steps = np.full(len(ues), self.interval_steps, dtype=np.int64)
        else:
            if next_interval_s is None:
                raise ValueError('a user-centric policy must return next_interval_s')
            steps = np.maximum(1, round_steps(next_interval_s, self.step_s))
        self.next_due[ues] = step + steps
        return steps

    def submit(self, step: int, ues: np.ndarray, hosts: np.ndarray, delay_s: float) -> int:
        """Queue a decision made on the snapshot of ``step``; returns its effect step."""
        effect = step + lag_steps(delay_s, self.step_s)
        heapq.heappush(self._queue, (effect, self._submitted, np.array(ues), np.array(hosts)))
        self._submitted += 1
        return effect

    def landing(self, step: int) -> List[Tuple[np.ndarray, np.ndarray]]:
        """Pop the decisions whose effect step is ``step`` (or earlier), oldest first."""
        out = []
        while self._queue and self._queue[0][0] <= step:
            _, _, ues, hosts = heapq.heappop(self._queue)
            out.append((ues, hosts))
        return out

    @property
    def pending(self) -> int:
        """Number of decisions still waiting for their effect step."""
        return len(self._queue)
