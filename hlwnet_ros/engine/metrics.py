"""Per-trial metric accumulators and the trial result (MODEL.md §3).

* Network throughput: the sum over UEs of min(rho C, R) at each step, averaged over *all*
  steps of the run (steps before the first decision lands count too).
* Satisfaction: min(rho C / R, 1), averaged over UEs and steps.
* Handovers: horizontal (LiFi-LiFi) and vertical (LiFi-WiFi) per run, also per UE per second.
* LB executions: per-UE decisions (the feedback cost) per UE, also per UE per second.
* Update interval: the mean of the intervals actually scheduled (whole steps, in seconds).
* Decision runtime: wall time of every ``Policy.decide`` call, seconds.
"""

from dataclasses import dataclass, field
from typing import Optional

import numpy as np


@dataclass
class TrialResult:
    """The outcome of one trial (one seed)."""

    seed: int
    """The trial's seed."""
    throughput_mbps: float
    """Network throughput, Mbps: the per-step sum over UEs, averaged over steps."""
    per_ue_throughput_mbps: np.ndarray
    """(N,) each UE's throughput averaged over steps, Mbps."""
    satisfaction: float
    """Mean over steps and UEs of min(rho C / R, 1)."""
    hho: int
    """Horizontal handovers in the run."""
    vho: int
    """Vertical handovers in the run."""
    handovers_per_ue_per_s: float
    """(hho + vho) / (N_u * duration)."""
    lb_executions_per_ue: float
    """Per-UE decisions / N_u."""
    lb_executions_per_ue_per_s: float
    """Per-UE decisions / (N_u * duration)."""
    mean_update_interval_s: float
    """Mean of the scheduled update intervals, seconds."""
    interval_sum_s: float
    """Sum of the scheduled update intervals, seconds (for pooling over trials)."""
    interval_count: int
    """Number of scheduled update intervals."""
    decision_runtimes_s: np.ndarray
    """Wall time of each ``decide`` call, seconds."""
    trace: Optional[dict] = field(default=None, repr=False)
    """Per-step arrays (``--trace``) or None."""

    @property
    def handovers(self) -> int:
        """Total handovers in the run."""
        return self.hho + self.vho

    def scalars(self) -> dict:
        """The JSON-safe scalar metrics of this trial."""
        return {
            'seed': self.seed,
            'throughput_mbps': self.throughput_mbps,
            'satisfaction': self.satisfaction,
            'handovers': {'hho': self.hho, 'vho': self.vho, 'total': self.handovers},
            'handovers_per_ue_per_s': self.handovers_per_ue_per_s,
            'lb_executions_per_ue': self.lb_executions_per_ue,
            'lb_executions_per_ue_per_s': self.lb_executions_per_ue_per_s,
            'mean_update_interval_s': self.mean_update_interval_s,
            'decision_runtime_s': runtime_summary(self.decision_runtimes_s),
        }


def runtime_summary(runtimes_s) -> dict:
    """``{'median', 'p99'}`` of decision runtimes in seconds (None when there were none)."""
    runtimes_s = np.asarray(runtimes_s, dtype=float)
    if runtimes_s.size == 0:
        return {'median': None, 'p99': None}
    return {'median': float(np.median(runtimes_s)),
            'p99': float(np.percentile(runtimes_s, 99))}


class Metrics:
    """Accumulates one trial's per-step throughput, handovers, decisions and intervals.

    Args:
        n_ues: number of UEs.
        n_steps: number of steps of the trial.
        step_s: step length, seconds.
        rates_mbps: (N,) data-rate requirements (for satisfaction).
        trace: also keep the per-step associations and positions.
    """

    def __init__(self, n_ues: int, n_steps: int, step_s: float, rates_mbps: np.ndarray,
                 trace: bool = False):
        self.n_ues, self.n_steps, self.step_s = n_ues, n_steps, step_s
        self.rates_mbps = np.asarray(rates_mbps, dtype=float)
        self.throughput = np.zeros((n_steps, n_ues))
        self.trace = trace
        self.association = np.zeros((n_steps, n_ues), dtype=np.int16) if trace else None
        self.positions = np.zeros((n_steps, n_ues, 2)) if trace else None
        self.hho = self.vho = 0
        self.decisions = 0
        self.runtimes_s = []
        self.interval_sum_steps = 0
        self.interval_count = 0

    def record_step(self, step: int, throughput_mbps: np.ndarray, hosts: np.ndarray,
                    positions: np.ndarray) -> None:
        """Store step ``step``'s per-UE throughput (and, with a trace, hosts and positions)."""
        self.throughput[step] = throughput_mbps
        if self.trace:
            self.association[step] = hosts
            self.positions[step] = positions

    def record_handovers(self, hho: int, vho: int) -> None:
        """Add the handovers of one landed decision."""
        self.hho += hho
        self.vho += vho

    def record_decision(self, n_deciding: int, runtime_s: float,
                        interval_steps: np.ndarray) -> None:
        """Count one ``decide`` call for ``n_deciding`` UEs and their booked intervals."""
        self.decisions += n_deciding
        self.runtimes_s.append(runtime_s)
        self.interval_sum_steps += int(np.sum(interval_steps))
        self.interval_count += len(interval_steps)

    def result(self, seed: int) -> TrialResult:
        """Reduce the accumulators to a :class:`TrialResult`."""
        duration_s = self.n_steps * self.step_s
        per_ue_s = self.n_ues * duration_s
        interval_sum_s = self.interval_sum_steps * self.step_s
        mean_interval = interval_sum_s / self.interval_count if self.interval_count else None
        satisfaction = float(np.mean(np.minimum(self.throughput / self.rates_mbps, 1.0)))
        trace = None
        if self.trace:
            trace = {'time_s': np.arange(self.n_steps) * self.step_s,
                     'association': self.association, 'throughput_mbps': self.throughput,
                     'positions': self.positions, 'rates_mbps': self.rates_mbps}
        return TrialResult(
            seed=seed,
            throughput_mbps=float(self.throughput.sum(axis=1).mean()),
            per_ue_throughput_mbps=self.throughput.mean(axis=0),
            satisfaction=satisfaction,
            hho=self.hho, vho=self.vho,
            handovers_per_ue_per_s=(self.hho + self.vho) / per_ue_s,
            lb_executions_per_ue=self.decisions / self.n_ues,
            lb_executions_per_ue_per_s=self.decisions / per_ue_s,
            mean_update_interval_s=mean_interval,
            interval_sum_s=interval_sum_s, interval_count=self.interval_count,
            decision_runtimes_s=np.asarray(self.runtimes_s, dtype=float),
            trace=trace)
