"""TDMA time shares within each AP, per-UE throughput and satisfaction (MODEL.md §3).

Every UE is served by one AP (``assoc[j]``, -1 = none) and gets a share ``rho_j`` of that
AP's time. Its throughput is ``min(rho_j * C_j, R_j)`` Mbps, where ``C_j`` is its link
capacity to the host and ``R_j`` its data-rate requirement, and its satisfaction is the
throughput over ``R_j`` (in [0, 1]).

Two allocations (``Scenario.allocation``):

* ``'equal'``: ``rho_j = 1 / N_i`` for the ``N_i`` UEs of AP ``i`` (every MS-ATCNN script
  and GT, the authors' ``opt_mode = 0``).
* ``'pf'``: per-AP proportional fairness on the capped rates, the paper's wording
  (MODEL.md §9.2), solved in closed form by water-filling (see :func:`pf_shares`).

Everything is vectorised over UEs (``np.bincount`` and sorted segments, no per-UE Python
loop): the engine calls it at every 10 ms step.
"""

import numpy as np

from hlwnet_ros.errors import ConfigError


def ap_loads(assoc: np.ndarray, n_aps: int) -> np.ndarray:
    """Number of UEs attached to each AP, ``(A,)`` int; UEs with ``assoc = -1`` are ignored."""
    assoc = np.asarray(assoc)
    return np.bincount(assoc[assoc >= 0], minlength=n_aps)


def host_capacity(assoc: np.ndarray, capacity_mbps: np.ndarray) -> np.ndarray:
    """Capacity of each UE's link to its host AP, ``(N,)`` Mbps (0 where ``assoc = -1``)."""
    assoc = np.asarray(assoc)
    served = assoc >= 0
    rows = np.arange(assoc.shape[0])
    return np.where(served, capacity_mbps[rows, np.where(served, assoc, 0)], 0.0)


def equal_shares(assoc: np.ndarray, n_aps: int) -> np.ndarray:
    """Equal time share ``1 / N_i`` of each UE on its host AP, ``(N,)`` (0 if unserved)."""
    assoc = np.asarray(assoc)
    served = assoc >= 0
    loads = ap_loads(assoc, n_aps)
    rho = np.zeros(assoc.shape[0])
    rho[served] = 1.0 / loads[assoc[served]]
    return rho


def pf_shares(assoc: np.ndarray, host_capacity_mbps: np.ndarray,
              rates_mbps: np.ndarray) -> np.ndarray:
    """Per-AP proportional-fair time shares on the capped rates, by water-filling.

    Within one AP the problem is ``max sum_j log min(rho_j C_j, R_j)`` subject to
    ``sum_j rho_j <= 1``, ``rho_j >= 0``. A share beyond ``d_j = R_j / C_j`` (the share that
    exactly meets the requirement) adds nothing, so an optimum has ``rho_j <= d_j``; on
    ``[0, d_j]`` the objective is ``log rho_j + log C_j``, concave and separable. The KKT
    conditions give one common share ``lambda`` (``1 / rho_j = mu``) for every UE that is not
    capped, and ``rho_j = d_j <= lambda`` for the capped ones: ``rho_j = min(d_j, lambda)``
    with ``sum_j min(d_j, lambda) = 1``. If ``sum_j d_j <= 1`` every UE is capped and
    ``rho_j = d_j`` (the AP keeps the remaining time idle; any larger shares give the same
    objective).

    ``lambda`` is found without iteration: with ``d`` sorted ascending, ``lambda_k =
    (1 - sum_{m<k} d_m) / (n - k)`` rises while ``d_k < lambda_k`` and falls afterwards, so
    ``lambda = max_k lambda_k``. ``d`` is clipped to 1 first (a share never exceeds the whole
    AP), which leaves the solution unchanged and keeps zero capacities finite.

    Args:
        assoc: (N,) host AP per UE, -1 = none.
        host_capacity_mbps: (N,) capacity of each UE's link to its host, Mbps.
        rates_mbps: (N,) data-rate requirements, Mbps (> 0).

    Returns:
        (N,) time shares (0 for unserved UEs).
    """
    assoc = np.asarray(assoc)
    served = np.flatnonzero(assoc >= 0)
    rho = np.zeros(assoc.shape[0])
    if served.size == 0:
        return rho
    cap = host_capacity_mbps[served]
    need = np.ones(served.size)
    np.divide(rates_mbps[served], cap, out=need, where=cap > 0)
    need = np.minimum(need, 1.0)
    hosts = assoc[served]
    order = np.lexsort((need, hosts))
    h_sorted, d_sorted = hosts[order], need[order]
    starts = np.flatnonzero(np.r_[True, h_sorted[1:] != h_sorted[:-1]])
    sizes = np.diff(np.r_[starts, h_sorted.size])
    segment = np.repeat(np.arange(starts.size), sizes)
    rank = np.arange(h_sorted.size) - starts[segment]
    excl = np.cumsum(d_sorted) - d_sorted
    excl_in_ap = excl - excl[starts][segment]
    lam = (1.0 - excl_in_ap) / (sizes[segment] - rank)
    lam_ap = np.maximum.reduceat(lam, starts)
    rho_sorted = np.minimum(d_sorted, lam_ap[segment])
    rho[served[order]] = rho_sorted
    return rho


def time_shares(assoc: np.ndarray, capacity_mbps: np.ndarray, rates_mbps: np.ndarray,
                sc) -> np.ndarray:
    """Time share of each UE on its host AP under ``sc.allocation``.

    Args:
        assoc: (N,) host AP per UE, -1 = none.
        capacity_mbps: (N, A) link capacities, Mbps.
        rates_mbps: (N,) data-rate requirements, Mbps.
        sc: the :class:`~hlwnet_ros.scenario.Scenario` (``allocation``: ``equal`` | ``pf``).

    Returns:
        (N,) shares in [0, 1]; the shares of one AP sum to at most 1.
    """
    if sc.allocation == 'equal':
        return equal_shares(assoc, capacity_mbps.shape[1])
    if sc.allocation == 'pf':
        return pf_shares(assoc, host_capacity(assoc, capacity_mbps), np.asarray(rates_mbps))
    raise ConfigError(f'allocation must be one of equal, pf; got {sc.allocation!r}')


def ue_throughput(assoc: np.ndarray, capacity_mbps: np.ndarray, rates_mbps: np.ndarray,
                  sc) -> np.ndarray:
    """Per-UE throughput ``min(rho * C_host, R)``, ``(N,)`` Mbps (0 for ``assoc = -1``)."""
    rates = np.asarray(rates_mbps, dtype=float)
    assoc = np.asarray(assoc)
    if sc.allocation == 'equal' and assoc.size and assoc.min() >= 0:
        # the engine's every-step case (everyone served): skip the masks
        loads = np.bincount(assoc, minlength=capacity_mbps.shape[1])
        cap = capacity_mbps[np.arange(assoc.shape[0]), assoc]
        return np.minimum(cap / loads[assoc], rates)
    rho = time_shares(assoc, capacity_mbps, rates, sc)
    return np.minimum(rho * host_capacity(assoc, capacity_mbps), rates)


def satisfaction(assoc: np.ndarray, capacity_mbps: np.ndarray, rates_mbps: np.ndarray,
                 sc) -> np.ndarray:
    """Per-UE satisfaction = throughput / requirement, ``(N,)`` in [0, 1]."""
    rates = np.asarray(rates_mbps, dtype=float)
    return ue_throughput(assoc, capacity_mbps, rates, sc) / rates


def mean_satisfaction(assoc: np.ndarray, capacity_mbps: np.ndarray, rates_mbps: np.ndarray,
                      sc) -> float:
    """Mean satisfaction over all UEs (the GT payoff when ``sc.allocation = 'equal'``)."""
    return float(np.mean(satisfaction(assoc, capacity_mbps, rates_mbps, sc)))
