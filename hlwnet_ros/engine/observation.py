"""Condition information: what a decision knows about the network (``--condition-info``).

* ``oracle``: every UE's row is its true state at the decision step.
* ``last-reported``: each UE reports its state (SINR, capacity, rate, position, velocity) only
  when it makes a decision; the observation for a decision at step ``n`` holds the current
  rows of the deciding UEs and the last reported rows of everyone else. Network-centric
  policies make everyone decide at once, so for them this equals ``oracle``.

The association is always the true one in effect: the network knows whom it serves.
"""

import numpy as np

from hlwnet_ros.engine.world import WorldState
from hlwnet_ros.policies.base import Observation

#: The per-UE rows of an observation (the WorldState attributes of the same names).
ROWS = ('sinr_db', 'capacity_mbps', 'rates_mbps', 'positions', 'velocities')


class ObservationBuilder:
    """Build the :class:`Observation` of each decision from the world state.

    Args:
        condition_info: ``'oracle'`` or ``'last-reported'``.
    """

    def __init__(self, condition_info: str):
        if condition_info not in ('oracle', 'last-reported'):
            raise ValueError(f'unknown condition_info {condition_info!r}')
        self.condition_info = condition_info
        self.reported = None
        """The last reported rows, a dict name -> array (``last-reported`` only)."""

    def build(self, state: WorldState, association: np.ndarray,
              ues: np.ndarray) -> Observation:
        """The observation for a decision by ``ues`` on the snapshot ``state``.

        Copies every array, so a policy cannot change the world. With ``last-reported`` the
        deciding UEs' rows are also stored as their new reports.
        """
        current = {name: getattr(state, name) for name in ROWS}
        if self.condition_info == 'oracle':
            rows = {name: value.copy() for name, value in current.items()}
        else:
            if self.reported is None:
                self.reported = {name: value.copy() for name, value in current.items()}
            for name, value in current.items():
                self.reported[name][ues] = value[ues]
            rows = {name: value.copy() for name, value in self.reported.items()}
        return Observation(step=state.step, time_s=state.time_s,
                           association=np.array(association, dtype=np.int64), **rows)
