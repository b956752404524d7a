"""Game-theory load balancing (MODEL.md §7.1), compiled with numba, and the ``gt`` policy.

The algorithm and every convention it shares with the baseline (candidate order, random
blocks, tie tolerance, stop rules) are specified in :mod:`.game_theory_reference`; for the
same random stream :func:`solve_gt` returns the same hosts as
:func:`~.game_theory_reference.solve_gt_reference`.

What makes it fast: a mutating UE ``i`` on AP ``o`` trying AP ``a`` changes only the
satisfaction of the UEs on ``o`` and ``a``. The kernel keeps three sums per AP: the
satisfaction of its UEs now, with one UE more and with one UE fewer; every candidate's mean
satisfaction then follows in O(1), so a mutation costs O(N_f). A move refreshes the UEs and
sums of the two APs involved in one O(N) sweep. The baseline pays O(N_f * N) per mutation
and O(N) per move, with numpy overhead on every candidate.

The kernel is compiled on first use and cached on disk (``cache=True``); the first call in
a fresh process loads it from the cache (``hlwnet bench gt`` reports that cost).
"""

import numba
import numpy as np

from hlwnet_ros.policies.base import Decision, Observation, Policy, PolicyContext
from hlwnet_ros.policies.game_theory_reference import (
    STOP_REASONS, TIE_TOLERANCE, GtResult, block_passes, check_inputs)

#: The authors' GT runtime per call (Python, their PC), every tenth UE count: N_u -> seconds
#: (mytopo ``runtime_GT_list``, MODEL.md §7.1).
JI2024_GT_RUNTIME_S = {10: 0.0151, 20: 0.0534, 30: 0.120, 40: 0.213, 50: 0.451,
                       60: 0.636, 70: 0.730, 80: 1.129, 90: 1.456, 100: 1.958}

# istate slots shared between the wrapper and the kernel
_MODE, _PASSES, _MUTATIONS, _MOVES = range(4)


@numba.njit(cache=True)
def _ratio_sat(cap_mbps, load, rate_mbps):
    """Equal-share satisfaction, the same expression as the baseline's (bitwise equal)."""
    return min(cap_mbps / (load * rate_mbps), 1.0)


@numba.njit(cache=True)
def _top_candidates(sinr, n_f):
    """The baseline's ``candidate_aps`` (stable descending order), by selection."""
    n_ues, n_aps = sinr.shape
    cands = np.empty((n_ues, n_f), dtype=np.int64)
    taken = np.zeros(n_aps, dtype=np.bool_)
    for k in range(n_ues):
        taken[:] = False
        for j in range(n_f):
            best = -1
            for a in range(n_aps):
                if not taken[a] and (best < 0 or sinr[k, a] > sinr[k, best]):
                    best = a
            taken[best] = True
            cands[k, j] = best
    return cands


@numba.njit(cache=True)
def _refresh(aps, cap, rates, assoc, loads, sat, cur, plus, minus):
    """Recompute the UEs' satisfaction and the per-AP sums of the APs flagged in ``aps``.

    Per AP: ``cur`` = sum of satisfactions now, ``plus`` = the sum if one more UE joined,
    ``minus`` = the sum of all its UEs at one UE fewer (``loads - 1``).
    """
    for a in range(cur.shape[0]):
        if aps[a]:
            cur[a] = 0.0
            plus[a] = 0.0
            minus[a] = 0.0
    for k in range(cap.shape[0]):
        host = assoc[k]
        if aps[host]:
            load = loads[host]
            sat[k] = _ratio_sat(cap[k, host], load, rates[k])
            cur[host] += sat[k]
            plus[host] += _ratio_sat(cap[k, host], load + 1, rates[k])
            if load > 1:
                minus[host] += _ratio_sat(cap[k, host], load - 1, rates[k])


@numba.njit(cache=True)
def _best_candidate(i, total, cap, rates, cands, assoc, loads, cur, plus, minus, payoff,
                    tol):
    """Best candidate AP of UE ``i`` by mean satisfaction (O(N_f)), ties to the highest SINR.

    ``payoff`` is an (N_f,) scratch buffer (no allocation per mutation).
    """
    n_ues = cap.shape[0]
    old = assoc[i]
    stay = 0.0
    if loads[old] > 1:
        stay = minus[old] - _ratio_sat(cap[i, old], loads[old] - 1, rates[i])
    n_f = cands.shape[1]
    for j in range(n_f):
        ap = cands[i, j]
        if ap == old:
            payoff[j] = total / n_ues
        else:
            joined = plus[ap] + _ratio_sat(cap[i, ap], loads[ap] + 1, rates[i])
            payoff[j] = (total - cur[old] - cur[ap] + stay + joined) / n_ues
    best = payoff[:n_f].max()
    for j in range(n_f):
        if payoff[j] >= best - tol:
            return cands[i, j]
    return old


@numba.njit(cache=True)
def _gt_setup(cap, sinr, rates, n_f):
    """SSS start (the first candidate is the argmax), loads, satisfaction and AP sums."""
    n_ues, n_aps = cap.shape
    cands = _top_candidates(sinr, n_f)
    assoc = cands[:, 0].copy()
    loads = np.zeros(n_aps, dtype=np.int64)
    for k in range(n_ues):
        loads[assoc[k]] += 1
    sat = np.empty(n_ues)
    sums = np.empty((3, n_aps))
    _refresh(np.ones(n_aps, dtype=np.bool_), cap, rates, assoc, loads, sat, sums[0],
             sums[1], sums[2])
    return cands, assoc, loads, sat, sums


@numba.njit(cache=True)
def _gt_block(cap, rates, cands, assoc, loads, sat, sums, istate, best_so_far, u_block,
              target, tol):
    """Run the passes of one random block; 0 = needs more numbers, else a stop code 1..3."""
    n_ues, n_aps = cap.shape
    cur, plus, minus = sums[0], sums[1], sums[2]
    flags = np.zeros(n_aps, dtype=np.bool_)
    payoff = np.empty(cands.shape[1])
    for r in range(u_block.shape[0]):
        total = sat.sum()
        avg = total / n_ues
        can_mutate = False
        for i in range(n_ues):
            p = 1.0 - sat[i] / avg if sat[i] < avg - tol else 0.0
            can_mutate = can_mutate or p > 0.0
            if u_block[r, i] < p:
                istate[_MUTATIONS] += 1
                old = assoc[i]
                new = _best_candidate(i, total, cap, rates, cands, assoc, loads, cur, plus,
                                      minus, payoff, tol)
                if new != old:
                    istate[_MOVES] += 1
                    loads[old] -= 1
                    loads[new] += 1
                    assoc[i] = new
                    flags[old] = flags[new] = True
                    _refresh(flags, cap, rates, assoc, loads, sat, cur, plus, minus)
                    flags[old] = flags[new] = False
                    total = sat.sum()
                    avg = total / n_ues
                    if avg > best_so_far[0] + tol:
                        istate[_MODE] = 0
                        best_so_far[0] = avg
                    else:
                        istate[_MODE] += 1
                else:
                    istate[_MODE] += 1
            if istate[_MODE] > n_ues:
                break
        istate[_PASSES] += 1
        if istate[_MODE] > n_ues:
            return 1
        if avg >= target:
            return 2
        if not can_mutate:
            return 3
    return 0


def solve_gt_detailed(capacity_mbps, sinr_db, rates_mbps, rng: np.random.Generator,
                      n_candidates: int = 5, target_satisfaction: float = 0.99,
                      max_rounds: int = 1000) -> GtResult:
    """Run GT and return the hosts with diagnostics; arguments as :func:`solve_gt`."""
    cap, sinr, rates, n_f = check_inputs(capacity_mbps, sinr_db, rates_mbps, n_candidates,
                                         target_satisfaction, max_rounds)
    n_ues = cap.shape[0]
    if n_ues == 0:
        return GtResult(np.zeros(0, dtype=np.int64), 0.0, 0, 0, 0, 'nash')
    cands, assoc, loads, sat, sums = _gt_setup(cap, sinr, rates, n_f)
    istate = np.zeros(4, dtype=np.int64)
    best_so_far = np.zeros(1)
    status, block = 0, 0
    while status == 0:
        n_pass = block_passes(block, int(istate[_PASSES]), max_rounds)
        if n_pass == 0:
            status = len(STOP_REASONS)
            break
        u_block = rng.random((n_pass, n_ues))
        block += 1
        status = _gt_block(cap, rates, cands, assoc, loads, sat, sums, istate, best_so_far,
                           u_block, float(target_satisfaction), TIE_TOLERANCE)
    return GtResult(assoc, float(np.mean(sat)), int(istate[_PASSES]),
                    int(istate[_MUTATIONS]), int(istate[_MOVES]), STOP_REASONS[status - 1])


def solve_gt(capacity_mbps, sinr_db, rates_mbps, rng: np.random.Generator,
             n_candidates: int = 5, target_satisfaction: float = 0.99,
             max_rounds: int = 1000) -> np.ndarray:
    """GT host AP of every UE, ``(N,)`` int (MODEL.md §7.1).

    Args:
        capacity_mbps: (N, A) link capacities, Mbps.
        sinr_db: (N, A) clipped SINRs, dB (SSS start, candidate order, ties).
        rates_mbps: (N,) data-rate requirements, Mbps (> 0).
        rng: the random stream (one U(0,1) per UE per pass, drawn in blocks).
        n_candidates: ``N_f``, the highest-SINR APs a mutating UE tries (clamped to A).
        target_satisfaction: stop after a pass whose mean satisfaction reaches this.
        max_rounds: at most this many passes over the UEs (infinite-loop guard).

    Raises:
        ConfigError: bad shapes, rates <= 0, or an out-of-range parameter.
    """
    return solve_gt_detailed(capacity_mbps, sinr_db, rates_mbps, rng, n_candidates,
                             target_satisfaction, max_rounds).assoc


def warm_up() -> None:
    """Compile (or load from the disk cache) the kernel now, so no timed call pays for it.

    The first call in a process costs about 0.5 s with a filled cache and several seconds
    without one; :class:`GtPolicy` calls this when it is built.
    """
    sinr = np.array([[10.0, 0.0], [0.0, 10.0], [5.0, 4.0]])
    solve_gt(20.0 * np.log2(1.0 + 10.0 ** (sinr / 10.0)), sinr, np.full(3, 100.0),
             np.random.default_rng(0))


def ji2024_gt_runtime_s(n_ues: int) -> float:
    """The authors' GT runtime for ``n_ues`` UEs, seconds.

    MODEL.md §7.1 lists every tenth value of their 91-entry table (N_u = 10..100); between
    those this interpolates linearly. Below 10 UEs it returns the 10-UE value; above 100 it
    extends the last segment linearly.
    """
    counts = np.array(sorted(JI2024_GT_RUNTIME_S), dtype=float)
    runtimes = np.array([JI2024_GT_RUNTIME_S[int(c)] for c in counts])
    if n_ues > counts[-1]:
        slope = (runtimes[-1] - runtimes[-2]) / (counts[-1] - counts[-2])
        return float(runtimes[-1] + slope * (n_ues - counts[-1]))
    return float(np.interp(n_ues, counts, runtimes))


class GtPolicy(Policy):
    """Network-centric GT: all UEs re-balanced every ``--interval`` from an SSS start."""

    name = 'gt'
    summary = ('game-theory load balancing (wang2017load): mutations from SSS towards the '
               'best mean satisfaction over the N_f strongest APs')
    schedule = 'network'

    def __init__(self, ctx: PolicyContext):
        """Keep the context and compile the kernel (``--runtime-lag measured`` times calls)."""
        super().__init__(ctx)
        warm_up()

    def decide(self, obs: Observation, ues: np.ndarray) -> Decision:
        """Solve GT for every UE of the observation and return the hosts of ``ues``."""
        sc = self.scenario
        result = solve_gt_detailed(obs.capacity_mbps, obs.sinr_db, obs.rates_mbps, self.rng,
                                   n_candidates=sc.gt_candidates,
                                   target_satisfaction=sc.gt_target_satisfaction,
                                   max_rounds=sc.gt_max_rounds)
        info = {'gt_passes': result.passes, 'gt_mutations': result.mutations,
                'gt_moves': result.moves, 'gt_stop': result.stop,
                'gt_mean_satisfaction': result.mean_satisfaction}
        return Decision(hosts=result.assoc[np.asarray(ues, dtype=np.int64)], info=info)

    def ji2024_runtime_s(self, n_ues: int) -> float:
        """The authors' GT runtime (see :func:`ji2024_gt_runtime_s`), seconds."""
        return ji2024_gt_runtime_s(n_ues)
