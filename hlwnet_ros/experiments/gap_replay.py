"""One run recorded once, then any host schedule on it evaluated exactly (gap decomposition).

A run's world (positions, velocities, SINR, capacity, rates) does not depend on the policy,
and under equal time sharing without handover interruption a step's throughput depends only
on the association in effect. So a run is recorded once (:func:`record_trace`): the world at
every step plus the hosts the ideal ATCNN@10ms gives every UE at every step (``decide_all``
on the step's snapshot, what ``atcnn`` with ``--interval 0.01`` lands) and, for the oracle
host, the hosts GT gives (one GT solve per step on the trial's policy generator). Every
schedule is then a choice of *update steps* per UE: at an update at step n the UE takes the
host series' entry at n and holds it until its next update (the engine's order: a decision
made on step n's snapshot lands at n with ideal lag, MODEL.md §8.3-8.4).

* fixed interval D (ATCNN@D, GT@D): every UE updates at 0, D, 2D, ...;
* the MSNN (MS-ATCNN): a UE updating at n takes ATCNN's host h and is due again after the
  MSNN interval of h's AP type on [SINR to h, theta, speed] at n (the engine's features);
* the oracle: a UE updating at n is due again after its *label* at (n, k), the longest
  T <= 2 s for which holding its host keeps it within dG of ATCNN@10ms
  (:func:`oracle_labels`). A label depends only on the recorded run, never on the schedule,
  so labels are one matrix per criterion and dG.

The recording runs ``lookahead`` steps past the run's end so a label near the end sees its
whole window; throughput and the gap count the run's own steps only. GT is solved on the
run's own steps only (no schedule reads it past the end). Besides the 2 s cap, the oracle
has an *uncapped* variant (:func:`uncapped_window`): T up to the run's own length, the
longest hold that can matter inside the run, for which the recording runs that far past.
"""

from dataclasses import dataclass
from typing import Optional

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning import msnn_labels

#: Oracle criteria: the two label criteria of :mod:`msnn_labels` and the network variant.
ORACLE_CRITERIA = ('paper', 'ji2024', 'network')
#: Steps of one label window (T up to 2 s on the 10 ms grid); ji2024 also reads step t0+W.
WINDOW = msnn_labels.grid_steps()
#: Steps recorded past the run's end (for the capped labels).
LOOKAHEAD = WINDOW + 1


def uncapped_window(n_run: int) -> int:
    """Label window of the uncapped oracle, steps: the run's own length (at least 2 s)."""
    return max(WINDOW, n_run)


@dataclass
class RunTrace:
    """A recorded run: world arrays and host series per step, ``S = n_run + LOOKAHEAD``."""

    capacity: np.ndarray
    """(S, N, A) link capacity, Mbps."""
    sinr: np.ndarray
    """(S, N, A) clipped SINR, dB."""
    positions: np.ndarray
    """(S, N, 2) metres."""
    velocities: np.ndarray
    """(S, N, 2) m/s."""
    rates: np.ndarray
    """(N,) data-rate requirements, Mbps."""
    atcnn: np.ndarray
    """(S, N) host of every UE under ATCNN decided on each step's snapshot."""
    gt: Optional[np.ndarray]
    """(S, N) host of every UE under GT solved on each step's snapshot (or None)."""
    n_run: int
    """Steps of the run itself (the gap counts these)."""
    step_s: float
    """Step length, seconds."""

    @property
    def n_ues(self) -> int:
        """Number of UEs."""
        return self.rates.shape[0]


def record_trace(cfg, seed: int, atcnn_model, with_gt: bool = True,
                 lookahead: int = LOOKAHEAD) -> RunTrace:
    """Record trial ``seed`` of ``cfg`` (world + ATCNN/GT host series), ``lookahead`` more steps.

    Args:
        cfg: the run's :class:`~hlwnet_ros.engine.run_config.RunConfig` (its policy is not
            used; its scenario must use equal time shares and no handover interruption).
        seed: the trial seed (the world is the engine's for that seed).
        atcnn_model: an :class:`~hlwnet_ros.learning.atcnn_inference.AtcnnModel`.
        with_gt: also solve GT at every step of the run (the policy generator of the
            trial); the rows past the run's end hold -1 (never read).
        lookahead: steps recorded past the run's end (a label window W needs W + 1).
    """
    from hlwnet_ros.engine.world import World
    from hlwnet_ros.policies.game_theory import solve_gt
    sc = cfg.scenario
    check_replayable(sc)
    world, policy_rng = World.for_trial(cfg, seed)
    n_total = cfg.n_steps + lookahead
    n, a = cfg.ues, sc.n_aps
    out = RunTrace(np.empty((n_total, n, a)), np.empty((n_total, n, a)),
                   np.empty((n_total, n, 2)), np.empty((n_total, n, 2)),
                   np.array(world.rates_mbps, dtype=float), np.empty((n_total, n), np.int64),
                   np.full((n_total, n), -1, np.int64) if with_gt else None, cfg.n_steps,
                   sc.step_s)
    for s in range(n_total):
        if s:
            world.advance()
        out.capacity[s], out.sinr[s] = world.capacity_mbps, world.sinr_db
        out.positions[s], out.velocities[s] = world.positions, world.velocities
        out.atcnn[s] = atcnn_model.decide_all(world.sinr_db, world.rates_mbps)
        if with_gt and s < cfg.n_steps:
            out.gt[s] = solve_gt(world.capacity_mbps, world.sinr_db, world.rates_mbps,
                                 policy_rng, n_candidates=sc.gt_candidates,
                                 target_satisfaction=sc.gt_target_satisfaction,
                                 max_rounds=sc.gt_max_rounds)
    return out


def check_replayable(sc) -> None:
    """Raise ConfigError unless a step's throughput depends on the association alone."""
    if sc.allocation != 'equal':
        raise ConfigError(f'gap-decomposition replays equal time shares only; the scenario '
                          f'has allocation = {sc.allocation!r}')
    if abs(sc.step_s - msnn_labels.STEP_S) > 1e-12:
        raise ConfigError(f'gap-decomposition needs the labels\' {msnn_labels.STEP_S} s step; '
                          f'the scenario has step_s = {sc.step_s}')
    if sc.handover_interruption:
        raise ConfigError('gap-decomposition does not model handover interruptions '
                          '(drop --handover-cost)')


# --- throughput of an association series ------------------------------------------------
def ap_loads(hosts: np.ndarray, n_aps: int) -> np.ndarray:
    """(S, A) number of UEs on each AP per step of a (S, N) host series."""
    n_steps = hosts.shape[0]
    flat = (np.arange(n_steps)[:, None] * n_aps + hosts).ravel()
    return np.bincount(flat, minlength=n_steps * n_aps).reshape(n_steps, n_aps)


def throughput(trace: RunTrace, hosts: np.ndarray, start: int = 0) -> np.ndarray:
    """(S', N) per-UE throughput min(C / N_i, R) of hosts (S', N) at steps start.. (Mbps)."""
    n_steps = hosts.shape[0]
    cap = np.take_along_axis(trace.capacity[start:start + n_steps], hosts[..., None],
                             axis=2)[..., 0]
    loads = np.take_along_axis(ap_loads(hosts, trace.capacity.shape[2]), hosts, axis=1)
    return np.minimum(cap / loads, trace.rates)


def network_mbps(trace: RunTrace, hosts: np.ndarray) -> float:
    """The run's network throughput (sum over UEs, mean over the run's steps), Mbps."""
    return float(throughput(trace, hosts[:trace.n_run]).sum(axis=1).mean())


# --- schedules --------------------------------------------------------------------------
@dataclass
class Schedule:
    """Every UE's update steps and the interval booked at each (whole steps)."""

    steps: np.ndarray
    """(U,) step of each update."""
    ues: np.ndarray
    """(U,) the updating UE."""
    intervals: np.ndarray
    """(U,) steps until that UE's next update (booked, even past the run's end)."""

    def mean_interval_s(self, step_s: float) -> float:
        """Mean booked interval, seconds (the engine's ``mean_update_interval_s``)."""
        return float(self.intervals.mean() * step_s) if self.intervals.size else float('nan')

    def hosts(self, series: np.ndarray, n_run: int) -> np.ndarray:
        """(n_run, N) hosts in effect when each update takes ``series[step, ue]``."""
        last = np.zeros((n_run, series.shape[1]), np.int64)
        for step, ue, span in zip(self.steps.tolist(), self.ues.tolist(),
                                  self.intervals.tolist()):
            last[step:step + span, ue] = step
        return np.take_along_axis(series[:n_run], last, axis=0)


def fixed_schedule(n_run: int, n_ues: int, interval_steps: int) -> Schedule:
    """Every UE at steps 0, D, 2D, ... (the network-centric schedule)."""
    at = np.arange(0, n_run, interval_steps)
    return Schedule(np.repeat(at, n_ues), np.tile(np.arange(n_ues), len(at)),
                    np.full(len(at) * n_ues, interval_steps, np.int64))


def label_schedule(labels: np.ndarray) -> Schedule:
    """Each UE due again after its label at its own update step; labels (n_run, N) steps."""
    steps, ues, spans = [], [], []
    n_run, n_ues = labels.shape
    for k in range(n_ues):
        t = 0
        column = labels[:, k].tolist()
        while t < n_run:
            span = max(1, int(column[t]))
            steps.append(t)
            ues.append(k)
            spans.append(span)
            t += span
    return Schedule(np.array(steps, np.int64), np.array(ues, np.int64),
                    np.array(spans, np.int64))


def msnn_schedule(trace: RunTrace, msnn, ap_xy: np.ndarray, ap_types: np.ndarray) -> tuple:
    """MS-ATCNN's schedule: ATCNN's host at each update, the MSNN's interval after it.

    Returns:
        ``(schedule, predicted_s)``: the schedule and the MSNN output (s) at each update.
    """
    from hlwnet_ros.engine.scheduler import round_steps
    from hlwnet_ros.learning.msnn_features import movement_angle_one
    steps, ues, spans, predicted = [], [], [], []
    for k in range(trace.n_ues):
        t = 0
        while t < trace.n_run:
            host = int(trace.atcnn[t, k])
            x, y = trace.positions[t, k].tolist()
            vx, vy = trace.velocities[t, k].tolist()
            theta = movement_angle_one(x, y, vx, vy, float(ap_xy[host, 0]),
                                       float(ap_xy[host, 1]))
            interval = msnn.interval_s(int(ap_types[host]), float(trace.sinr[t, k, host]),
                                       theta, float(np.hypot(vx, vy)))
            span = max(1, int(round_steps(interval, trace.step_s)))
            steps.append(t)
            ues.append(k)
            spans.append(span)
            predicted.append(interval)
            t += span
    schedule = Schedule(np.array(steps, np.int64), np.array(ues, np.int64),
                        np.array(spans, np.int64))
    return schedule, np.array(predicted)


# --- oracle labels ----------------------------------------------------------------------
def oracle_labels(trace: RunTrace, criterion: str, degradations, block: int = 50) -> dict:
    """``{dG: (n_run, N) label in steps}``: each UE's longest hold at each update step.

    :func:`oracle_labels_windows` with the 2 s cap alone.
    """
    return oracle_labels_windows(trace, criterion, degradations, (WINDOW,), block)[WINDOW]


def oracle_labels_windows(trace: RunTrace, criterion: str, degradations, windows,
                          block: int = 50) -> dict:
    """``{window: {dG: (n_run, N) label in steps}}``: the labels under each cap at once.

    The host held from t0 is ATCNN's at t0; labels follow :mod:`msnn_labels` (rule
    ``max``, T on the 10 ms grid up to the window, 2 s = :data:`WINDOW` being the paper's
    cap; the same comparisons and float tolerance):

    * ``paper``: only the target holds; everyone else follows ATCNN@10ms; the target's
      average throughput over [t0, t0 + T] against its ATCNN@10ms average;
    * ``ji2024``: every UE holds its host of t0; the target's throughput at t0 + T against
      its own at t0 (first drop, searched from 20 ms);
    * ``network``: every UE holds its host of t0 (as in deployment, all hosts stale at
      once); the target's average over [t0, t0 + T] against its ATCNN@10ms average.

    ``block`` reference instants are labelled together (one set of cumulative sums serves
    every dG and window; a label under a smaller window is the larger one's read on its
    first steps). The recording must run ``max(windows) + 1`` steps past the run's end.
    """
    if criterion not in ORACLE_CRITERIA:
        raise ConfigError(f'oracle criterion must be one of {", ".join(ORACLE_CRITERIA)}; '
                          f'got {criterion!r}')
    windows = sorted({int(w) for w in windows})
    big = windows[-1]
    if windows[0] < 1 or trace.capacity.shape[0] < trace.n_run + big + 1:
        raise ConfigError(f'label windows {windows} need {big + 1} recorded steps past the '
                          f'run; the trace has {trace.capacity.shape[0] - trace.n_run}')
    n, n_aps = trace.n_ues, trace.capacity.shape[2]
    ues = np.arange(n)[None, None, :]
    ideal_loads = ap_loads(trace.atcnn, n_aps)
    ideal = throughput(trace, trace.atcnn)
    out = {w: {dg: np.empty((trace.n_run, n), np.int64) for dg in degradations}
           for w in windows}
    block = max(1, block * WINDOW // big)  # the same memory per block whatever the window
    for first in range(0, trace.n_run, block):
        t0 = np.arange(first, min(first + block, trace.n_run))
        at = t0[:, None] + np.arange(big + 1)[None, :]                 # (B, W + 1)
        h0 = trace.atcnn[t0]                                           # (B, N)
        cap = trace.capacity[at[:, :, None], ues, h0[:, None, :]]      # (B, W + 1, N)
        if criterion == 'paper':
            moved = trace.atcnn[at] != h0[:, None, :]  # the target adds one UE to h0
            load = ideal_loads[at[:, :, None], h0[:, None, :]] + moved
        else:
            load = np.take_along_axis(ap_loads(h0, n_aps), h0, axis=1)[:, None, :]
        held = np.minimum(cap / load, trace.rates)
        if criterion == 'ji2024':
            for dg in degradations:
                first_drop = _first_drop(held, dg)  # big where none
                for w in windows:
                    out[w][dg][t0] = np.minimum(first_drop, w)
        else:
            held_sum = np.cumsum(held[:, :big], axis=1)
            ideal_sum = np.cumsum(ideal[at[:, :big]], axis=1)
            for dg in degradations:
                ok = _meets(held_sum, ideal_sum, dg)
                ok[:, 0] = True
                for w in windows:                                      # last ok + 1
                    out[w][dg][t0] = w - np.argmax(ok[:, w - 1::-1], axis=1)
    return out


def _meets(value: np.ndarray, reference: np.ndarray, degradation: float) -> np.ndarray:
    """``msnn_labels``' comparison: value >= (1 - dG) reference, with its float slack."""
    bound = (1.0 - degradation) * reference
    return value >= bound - msnn_labels._REL_TOL * np.abs(bound)


def _first_drop(held: np.ndarray, degradation: float) -> np.ndarray:
    """(B, N) ji2024 labels in steps from held throughputs (B, W + 1, N) (W where none)."""
    bad = ~_meets(held[:, 2:], held[:, :1], degradation)
    first = np.where(bad.any(axis=1), bad.argmax(axis=1) + 2, -1)
    return np.where(first > 0, first - 1, held.shape[1] - 1)
