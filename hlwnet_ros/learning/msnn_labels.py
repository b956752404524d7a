"""MSNN update-interval labels: the throughput-degradation criterion (MODEL.md §8.2, §9.3).

A label is the longest update interval T on the 10 ms grid over which a target UE may keep
its host AP of t0 while losing at most ``degradation`` (5 %) of throughput. Two criteria:

* ``paper`` [PAPER]: the interval average of the target's throughput with its host held at
  y(t0) (the "stale" arm) against the interval average of the ideal ATCNN re-run every step
  (the "ideal" arm). The other UEs follow the ideal ATCNN in both arms, so the arms differ
  only in the target's host: :func:`paper_arms` derives both from one ideal run.
  T* = max{T : avg_stale(t0 -> T) >= (1 - dG) * avg_ideal(t0 -> T)}.
* ``ji2024`` [CODE, the authors' scripts]: every UE holds its host of t0; the target's
  instantaneous throughput at t0 + T is compared with its throughput at t0; the label is the
  grid point before the first drop below (1 - dG) (searched from 20 ms), or 2 s.

Everything here is a pure function on arrays: throughputs are (K, S) per target and step,
step m being t0 + m * step_s.
"""

import numpy as np

#: Allowed throughput degradation dG (fraction).
DEGRADATION = 0.05
#: Grid step of T and of the ideal ATCNN re-runs, seconds.
STEP_S = 0.01
#: Label cap (the paper's 2 s), seconds.
MAX_INTERVAL_S = 2.0
#: Shortest label (one grid step), seconds.
MIN_INTERVAL_S = 0.01
#: Criterion names.
CRITERIA = ('paper', 'ji2024')
#: Criterion of the shipped default MSNNs (``msnn_criterion`` when not given): ``ji2024``
#: labels at dG = 10 %, the candidate the gap decomposition's oracle ranks best on Table III
#: and Fig. 5 together (issue 13; REPRODUCTION.md, "What this simulator reproduces").
DEFAULT_CRITERION = 'ji2024'
#: Relative tolerance of the throughput comparisons (float noise on equal arms).
_REL_TOL = 1e-9


def grid_steps(max_interval_s: float = MAX_INTERVAL_S, step_s: float = STEP_S) -> int:
    """Number of grid points of T in [step_s, max_interval_s] (200 for 10 ms and 2 s)."""
    return int(round(max_interval_s / step_s))


def paper_labels(stale_thr: np.ndarray, ideal_thr: np.ndarray, *,
                 degradation: float = DEGRADATION, step_s: float = STEP_S,
                 rule: str = 'max') -> np.ndarray:
    """Labels by the paper's interval-average criterion.

    Args:
        stale_thr: (K, S) target throughput with its host held at y(t0), step m at
            t0 + m * step_s; S grid points give T up to S * step_s.
        ideal_thr: (K, S) target throughput under the ideal ATCNN at the same steps.
        degradation: allowed drop dG of the stale average below the ideal average.
        step_s: grid step, seconds.
        rule: ``'max'`` = the largest T meeting the bound (the paper's max{...});
            ``'first'`` = the T just before the first violation.

    Returns:
        (K,) labels in seconds on the grid, in [step_s, S * step_s]. T = step_s always meets
        the bound (both arms share the host at t0).
    """
    stale = np.atleast_2d(np.asarray(stale_thr, dtype=float))
    ideal = np.atleast_2d(np.asarray(ideal_thr, dtype=float))
    if stale.shape != ideal.shape:
        raise ValueError(f'stale {stale.shape} and ideal {ideal.shape} arms differ in shape')
    # Cumulative sums compare the averages without dividing by M (same M on both sides).
    ok = _meets(np.cumsum(stale, axis=1), np.cumsum(ideal, axis=1), degradation)
    ok[:, 0] = True
    return _label_from_ok(ok, step_s, rule)


def ji2024_labels(held_thr: np.ndarray, *, degradation: float = DEGRADATION,
                  step_s: float = STEP_S) -> np.ndarray:
    """Labels by the authors' instantaneous criterion (every UE held at its host of t0).

    Args:
        held_thr: (K, S + 1) target throughput at t0 + s * step_s, s = 0..S, with the whole
            association frozen at t0; column 0 is the reference.
        degradation: allowed drop dG below the throughput at t0.
        step_s: grid step, seconds.

    Returns:
        (K,) labels: (s - 1) * step_s for the first s >= 2 with a drop below
        (1 - dG) * thr(t0), else S * step_s (the cap).
    """
    held = np.atleast_2d(np.asarray(held_thr, dtype=float))
    n_grid = held.shape[1] - 1
    # The authors search from T = 20 ms; a drop at 10 ms alone is not seen.
    ok = _meets(held[:, 2:], held[:, :1], degradation)
    bad = ~ok
    first = np.where(bad.any(axis=1), bad.argmax(axis=1) + 2, -1)
    return _on_grid(np.where(first > 0, first - 1, n_grid), step_s)


def paper_arms(capacity: np.ndarray, rates: np.ndarray, ideal_hosts: np.ndarray,
               targets: np.ndarray) -> tuple:
    """Stale and ideal throughput of each target under equal-share TDMA (rho = 1/N_i).

    The ideal arm is one association per step (every UE follows ATCNN); a target's stale
    arm swaps only its own host for its host at step 0, so its throughput follows from the
    ideal per-AP loads plus one UE where the held host is not the ideal one.

    Args:
        capacity: (S, N, A) link capacities, Mbps.
        rates: (N,) requirements, Mbps (throughput is capped at the requirement).
        ideal_hosts: (S, N) ideal-ATCNN hosts per step.
        targets: (K,) UE indices.

    Returns:
        ``(stale, ideal)``, each (K, S) Mbps.
    """
    capacity = np.asarray(capacity, dtype=float)
    hosts = np.asarray(ideal_hosts, dtype=np.int64)
    targets = np.asarray(targets, dtype=np.int64)
    n_steps, _, n_aps = capacity.shape
    loads = np.zeros((n_steps, n_aps))
    np.add.at(loads, (np.repeat(np.arange(n_steps), hosts.shape[1]), hosts.ravel()), 1.0)
    steps = np.arange(n_steps)[:, None]
    own = hosts[:, targets]                                   # (S, K) ideal host
    held = np.broadcast_to(own[0], own.shape)                 # (S, K) host of t0
    rate = np.asarray(rates, dtype=float)[targets]
    ideal = capacity[steps, targets, own] / loads[steps, own]
    held_load = loads[steps, held] + (own != held)
    stale = capacity[steps, targets, held] / held_load
    return np.minimum(stale, rate).T, np.minimum(ideal, rate).T


def paper_arms_general(capacity: np.ndarray, rates: np.ndarray, ideal_hosts: np.ndarray,
                       targets: np.ndarray, throughput_fn) -> tuple:
    """:func:`paper_arms` for any allocation: ``throughput_fn(assoc, capacity, rates)``.

    One allocation per target and step (slow; for proportional fairness).
    """
    hosts = np.asarray(ideal_hosts, dtype=np.int64)
    n_steps = hosts.shape[0]
    stale = np.empty((len(targets), n_steps))
    ideal = np.empty((len(targets), n_steps))
    for s in range(n_steps):
        thr = throughput_fn(hosts[s], capacity[s], rates)
        ideal[:, s] = thr[targets]
        for i, k in enumerate(targets):
            assoc = hosts[s].copy()
            assoc[k] = hosts[0, k]
            stale[i, s] = throughput_fn(assoc, capacity[s], rates)[k]
    return stale, ideal


def held_throughput(capacity: np.ndarray, rates: np.ndarray, hosts0: np.ndarray,
                    throughput_fn) -> np.ndarray:
    """(N, S) throughput of every UE per step with the association frozen at ``hosts0``."""
    return np.stack([throughput_fn(hosts0, capacity[s], rates)
                     for s in range(capacity.shape[0])], axis=1)


def _meets(value: np.ndarray, reference: np.ndarray, degradation: float) -> np.ndarray:
    bound = (1.0 - degradation) * reference
    return value >= bound - _REL_TOL * np.abs(bound)


def _label_from_ok(ok: np.ndarray, step_s: float, rule: str) -> np.ndarray:
    n_grid = ok.shape[1]
    if rule == 'max':
        last = n_grid - 1 - np.argmax(ok[:, ::-1], axis=1)
    elif rule == 'first':
        bad = ~ok
        last = np.where(bad.any(axis=1), bad.argmax(axis=1) - 1, n_grid - 1)
    else:
        raise ValueError(f"rule must be 'max' or 'first', got {rule!r}")
    return _on_grid(last + 1, step_s)


def _on_grid(n_steps: np.ndarray, step_s: float) -> np.ndarray:
    # Rounded so 30 steps read 0.3, not 0.30000000000000004.
    return np.round(n_steps * step_s, 9)
