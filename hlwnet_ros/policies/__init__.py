"""Load-balancing policies behind one interface (:mod:`hlwnet_ros.policies.base`).

Policies are found by name through :mod:`hlwnet_ros.policies.registry`, which imports
their modules lazily (GT pulls in numba; the ATCNN family its weights).
"""

from hlwnet_ros.policies.base import Decision, Observation, Policy, PolicyContext
from hlwnet_ros.policies.registry import get_policy_class, make_policy, policy_names

__all__ = ['Decision', 'Observation', 'Policy', 'PolicyContext', 'get_policy_class',
           'make_policy', 'policy_names']
