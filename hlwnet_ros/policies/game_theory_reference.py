"""Game-theory load balancing, a plain numpy transcription of MODEL.md §7.1 (the baseline).

This module is the specification of GT in this package: :mod:`.game_theory` compiles the
same algorithm with incremental satisfaction updates and must return the same decisions
for the same random stream, so the conventions both share live here:

* Start from SSS (:func:`~hlwnet_ros.policies.sss.sss_hosts`); the payoff is the mean
  satisfaction ``min(C / (N_i R), 1)`` under equal time shares.
* Each pass visits the UEs in order; UE ``i`` mutates with probability
  ``1 - sat_i / avg`` when ``sat_i < avg``, then tries its ``N_f`` highest-SINR APs
  (:func:`candidate_aps`) and joins the best payoff, ties to the highest SINR.
* Stop when more than ``N`` consecutive mutations bring no improvement of the mean
  (the authors' Nash rule ``mode > N``), after a pass whose mean reaches the target, after a
  pass in which no UE can mutate (the authors' infinite loop, guarded), or after
  ``max_rounds`` passes.
* Randomness: one U(0,1) number per UE per pass, drawn as ``rng.random((P, N))`` blocks of
  ``P`` passes (:func:`block_passes`), also for UEs that cannot mutate (as the authors'
  code draws one per UE visit).
* Mean satisfactions closer than :data:`TIE_TOLERANCE` count as equal: a from-scratch sum
  and an incremental one differ by rounding (~1e-15), and must not break ties differently.
"""

from dataclasses import dataclass

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.policies.sss import sss_hosts

#: Mean-satisfaction differences below this are ties (and not improvements).
TIE_TOLERANCE = 1e-9
#: Passes drawn in the first random block; later blocks double up to :data:`MAX_BLOCK_PASSES`.
FIRST_BLOCK_PASSES = 8
#: Largest random block, in passes.
MAX_BLOCK_PASSES = 64

#: Stop reasons, in the order of the compiled kernel's status codes 1..4.
STOP_REASONS = ('nash', 'target', 'no-mutation', 'max-rounds')


@dataclass
class GtResult:
    """Outcome of one GT call."""

    assoc: np.ndarray
    """(N,) host AP of every UE."""
    mean_satisfaction: float
    """Mean satisfaction of ``assoc`` (equal shares)."""
    passes: int
    """Passes over the UEs that were run."""
    mutations: int
    """Mutation events (a UE tried its candidates)."""
    moves: int
    """Mutations that changed the UE's host."""
    stop: str
    """Why it stopped: one of :data:`STOP_REASONS`."""


def check_inputs(capacity_mbps, sinr_db, rates_mbps, n_candidates, target_satisfaction,
                 max_rounds):
    """Validate GT inputs; return float64 ``(capacity, sinr, rates)`` and the clamped ``N_f``."""
    cap = np.ascontiguousarray(capacity_mbps, dtype=np.float64)
    sinr = np.ascontiguousarray(sinr_db, dtype=np.float64)
    rates = np.ascontiguousarray(rates_mbps, dtype=np.float64)
    if cap.ndim != 2 or sinr.shape != cap.shape or rates.shape != (cap.shape[0],):
        raise ConfigError(f'GT needs capacity and SINR of shape (N, A) and rates (N,); got '
                          f'{cap.shape}, {sinr.shape}, {rates.shape}')
    if cap.shape[0] and not np.all(rates > 0):
        raise ConfigError('GT needs data-rate requirements > 0 Mbps')
    if isinstance(n_candidates, bool) or not isinstance(n_candidates, (int, np.integer)) \
            or n_candidates < 1:
        raise ConfigError(f'gt_candidates must be an integer >= 1, got {n_candidates!r}')
    if not 0.0 <= target_satisfaction <= 1.0:
        raise ConfigError(f'gt_target_satisfaction must be in [0, 1], got {target_satisfaction}')
    if isinstance(max_rounds, bool) or not isinstance(max_rounds, (int, np.integer)) \
            or max_rounds < 1:
        raise ConfigError(f'gt_max_rounds must be an integer >= 1, got {max_rounds!r}')
    return cap, sinr, rates, int(min(n_candidates, cap.shape[1]))


def candidate_aps(sinr_db: np.ndarray, n_candidates: int) -> np.ndarray:
    """The ``N_f`` highest-SINR APs of every UE, best first, ``(N, N_f)`` int.

    Equal SINRs keep the lower AP index first (stable sort), so ties to the highest SINR
    then go to the lowest index.
    """
    order = np.argsort(-sinr_db, axis=1, kind='stable')
    return np.ascontiguousarray(order[:, :n_candidates].astype(np.int64))


def block_passes(block_index: int, passes_done: int, max_rounds: int) -> int:
    """How many passes the random block number ``block_index`` covers (0 = stop)."""
    size = min(FIRST_BLOCK_PASSES << min(block_index, 30), MAX_BLOCK_PASSES)
    return max(0, min(size, max_rounds - passes_done))


def equal_share_satisfaction(assoc, capacity_mbps, rates_mbps) -> np.ndarray:
    """Satisfaction ``min(C_host / (N_host R), 1)`` of every UE, from scratch, ``(N,)``."""
    loads = np.bincount(assoc, minlength=capacity_mbps.shape[1])
    host_cap = capacity_mbps[np.arange(assoc.shape[0]), assoc]
    return np.minimum(host_cap / (loads[assoc] * rates_mbps), 1.0)


def mutation_probability(sat_i: float, avg: float) -> float:
    """``1 - sat_i / avg`` for a UE below the mean (by more than the tie tolerance), else 0."""
    if sat_i < avg - TIE_TOLERANCE:
        return 1.0 - sat_i / avg
    return 0.0


def _best_candidate(i, assoc, cands, cap, rates) -> int:
    """Try every candidate AP for UE ``i`` (mean satisfaction from scratch); return the best."""
    payoff = np.empty(cands.shape[0])
    for j, ap in enumerate(cands):
        assoc[i] = ap
        payoff[j] = np.mean(equal_share_satisfaction(assoc, cap, rates))
    # cands are sorted by SINR, so the first near-maximal payoff is the highest-SINR tie
    return int(cands[np.flatnonzero(payoff >= payoff.max() - TIE_TOLERANCE)[0]])


def solve_gt_reference_detailed(capacity_mbps, sinr_db, rates_mbps, rng: np.random.Generator,
                                n_candidates: int = 5, target_satisfaction: float = 0.99,
                                max_rounds: int = 1000) -> GtResult:
    """Run GT (MODEL.md §7.1) the straightforward way; see the module docstring."""
    cap, sinr, rates, n_f = check_inputs(capacity_mbps, sinr_db, rates_mbps, n_candidates,
                                         target_satisfaction, max_rounds)
    n_ues = cap.shape[0]
    assoc = sss_hosts(sinr)
    if n_ues == 0:
        return GtResult(assoc, 0.0, 0, 0, 0, 'nash')
    cands = candidate_aps(sinr, n_f)
    sat = equal_share_satisfaction(assoc, cap, rates)
    avg = float(np.mean(sat))
    mode, best_so_far, passes, mutations, moves = 0, 0.0, 0, 0, 0
    stop, block = None, 0
    while stop is None:
        n_pass = block_passes(block, passes, max_rounds)
        if n_pass == 0:
            stop = 'max-rounds'
            break
        u_block = rng.random((n_pass, n_ues))
        block += 1
        for u in u_block:
            avg = float(np.mean(sat))
            can_mutate = False
            for i in range(n_ues):
                p = mutation_probability(sat[i], avg)
                can_mutate |= p > 0.0
                if u[i] < p:
                    mutations += 1
                    old = assoc[i]
                    assoc[i] = _best_candidate(i, assoc, cands[i], cap, rates)
                    if assoc[i] != old:
                        moves += 1
                        sat = equal_share_satisfaction(assoc, cap, rates)
                        avg = float(np.mean(sat))
                        if avg > best_so_far + TIE_TOLERANCE:
                            mode, best_so_far = 0, avg
                        else:
                            mode += 1
                    else:
                        mode += 1
                if mode > n_ues:
                    break
            passes += 1
            if mode > n_ues:
                stop = 'nash'
            elif avg >= target_satisfaction:
                stop = 'target'
            elif not can_mutate:
                stop = 'no-mutation'
            if stop is not None:
                break
    return GtResult(assoc, float(np.mean(sat)), passes, mutations, moves, stop)


def solve_gt_reference(capacity_mbps, sinr_db, rates_mbps, rng: np.random.Generator,
                       n_candidates: int = 5, target_satisfaction: float = 0.99,
                       max_rounds: int = 1000) -> np.ndarray:
    """GT host AP of every UE, ``(N,)`` int: the baseline for :func:`.game_theory.solve_gt`.

    Takes the same arguments and, for the same random stream, returns the same hosts.
    """
    return solve_gt_reference_detailed(capacity_mbps, sinr_db, rates_mbps, rng, n_candidates,
                                       target_satisfaction, max_rounds).assoc
