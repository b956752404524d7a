"""One trial, step by step: the exact order of operations the node graph must reproduce.

Construction (step 0 before anything else): the :class:`~hlwnet_ros.engine.world.World` is
built from the trial seed (generators [mobility, traffic, policy], docs/architecture.md), the
policy from the third generator, and every UE is associated by SSS (argmax SINR at step 0;
ties go to the lower AP index). This initial association is not a handover.

Each step ``n = 0 .. n_steps-1`` then does, in this order:

1. **Snapshot**: the world state at ``n`` (positions, velocities, SINR, capacity, rates).
2. **Decide**: the UEs due at ``n`` (:meth:`Scheduler.due`) get one ``Policy.decide`` call on
   an observation built from the snapshot (oracle or last-reported rows; the association in
   effect before this step's landings). The call is timed; the decision is queued to take
   effect at ``n + ceil(delay / step_s)`` (delay 0, the measured runtime, or the authors'
   runtime); user-centric UEs book their next update ``round(next_interval_s / step_s)``
   (at least 1) steps later.
3. **Land**: every queued decision whose effect step is ``n`` is applied, oldest first;
   changed hosts count as handovers (hho/vho) and start an interruption when the scenario
   models one. Decisions landing at step 0 complete the initial association instead (no
   handovers), so with ``ideal`` lag the first decision serves from step 0; with a lag the
   UEs hold the SSS association until it lands.
4. **Serve**: throughput of step ``n`` = min(rho C, R) with the association in effect
   (``network.allocation.ue_throughput``), zero for UEs inside an interruption; recorded.
5. **Advance**: the world moves to ``n + 1`` (not after the last step).

Decisions whose effect step lies beyond the run are dropped. Every step counts in the means.
"""

import time

import numpy as np

from hlwnet_ros.engine.association import Association
from hlwnet_ros.engine.metrics import Metrics, TrialResult
from hlwnet_ros.engine.observation import ObservationBuilder
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.engine.scheduler import Scheduler
from hlwnet_ros.engine.world import World
from hlwnet_ros.network.allocation import ue_throughput
from hlwnet_ros.policies.base import Decision, Policy, PolicyContext
from hlwnet_ros.policies.registry import make_policy
from hlwnet_ros.policies.sss import sss_hosts


def make_trial_policy(cfg: RunConfig, rng: np.random.Generator) -> Policy:
    """Build ``cfg.policy`` for one trial with the trial's policy generator."""
    ctx = PolicyContext(scenario=cfg.scenario, n_ues=cfg.ues, rng=rng,
                        interval_s=cfg.interval_s, options=dict(cfg.policy_options))
    return make_policy(cfg.policy, ctx)


class TrialRunner:
    """The state machine of one trial; :meth:`step` performs one step (module docstring).

    Args:
        cfg: the run configuration.
        seed: the trial's seed.
        trace: keep per-step associations and positions for ``--trace``.
        channel: a channel object to use instead of the process-wide cached one.
        policy: a policy instance to use instead of building ``cfg.policy`` (tests, nodes).
    """

    def __init__(self, cfg: RunConfig, seed: int, trace: bool = False, channel=None,
                 policy: Policy = None):
        sc = cfg.scenario
        self.cfg, self.seed, self.scenario = cfg, seed, sc
        self.n_steps = cfg.n_steps
        self.world, policy_rng = World.for_trial(cfg, seed, channel=channel)
        self.policy = policy if policy is not None else make_trial_policy(cfg, policy_rng)
        interval = cfg.interval_steps if self.policy.schedule == 'network' else None
        self.scheduler = Scheduler(self.policy.schedule, cfg.ues, sc.step_s, interval)
        self.observations = ObservationBuilder(cfg.condition_info)
        self.association = Association(sc, sss_hosts(self.world.sinr_db))
        self.metrics = Metrics(cfg.ues, self.n_steps, sc.step_s, self.world.rates_mbps, trace)
        self.last_throughput = np.zeros(cfg.ues)
        """(N,) per-UE throughput of the last served step, Mbps."""
        self.steps_served = 0
        """Number of steps performed so far."""

    @property
    def done(self) -> bool:
        """True once every step has been served."""
        return self.steps_served >= self.n_steps

    def step(self) -> int:
        """Snapshot, decide, land, serve and advance once; returns the index of the step served."""
        if self.done:
            raise RuntimeError('the trial has already served all its steps')
        n = self.world.step
        state = self.world.state()
        ues = self.scheduler.due(n)
        if len(ues):
            self._decide(state, ues)
        self._land(n)
        self._serve(state)
        self.steps_served += 1
        if self.steps_served < self.n_steps:
            self.world.advance()
        return n

    def _land(self, n: int) -> None:
        """Move the UEs whose decisions take effect at step ``n`` (handovers counted)."""
        for landed_ues, hosts in self.scheduler.landing(n):
            hho, vho = self.association.apply(n, landed_ues, hosts, count=n > 0)
            self.metrics.record_handovers(hho, vho)

    def _decide(self, state, ues: np.ndarray) -> None:
        obs = self.observations.build(state, self.association.hosts, ues)
        start = time.perf_counter()
        decision = self.policy.decide(obs, ues)
        self.accept(state.step, ues, decision, time.perf_counter() - start)

    def accept(self, step: int, ues: np.ndarray, decision: Decision, runtime_s: float) -> int:
        """Book a decision made for ``ues`` on the snapshot of ``step``; returns its effect step.

        Reschedules the deciding UEs, queues the hosts for their effect step and counts the
        decision. :meth:`step` calls it for its own policy; a node that receives decisions
        from elsewhere can call it directly (at the step of the snapshot, before landing).
        """
        hosts = np.asarray(decision.hosts, dtype=np.int64)
        if hosts.shape != (len(ues),):
            raise ValueError(f'policy {self.cfg.policy!r} returned {hosts.shape} hosts for '
                             f'{len(ues)} UEs')
        intervals = self.scheduler.reschedule(step, ues, decision.next_interval_s)
        self.metrics.record_decision(len(ues), runtime_s, intervals)
        return self.scheduler.submit(step, ues, hosts, self._delay_s(runtime_s))

    def _delay_s(self, runtime_s: float) -> float:
        lag = self.cfg.runtime_lag
        if lag == 'ideal':
            return 0.0
        if lag == 'measured':
            return runtime_s
        return float(self.policy.ji2024_runtime_s(self.cfg.ues))

    def _serve(self, state) -> None:
        thr = np.array(ue_throughput(self.association.hosts, state.capacity_mbps,
                                     state.rates_mbps, self.scenario), dtype=float)
        if self.association.hho_steps or self.association.vho_steps:
            thr[self.association.interrupted(state.step)] = 0.0
        self.last_throughput = thr
        self.metrics.record_step(state.step, thr, self.association.hosts, state.positions)

    def run(self) -> TrialResult:
        """Run every remaining step and return the trial's result."""
        while not self.done:
            self.step()
        return self.metrics.result(self.seed)


def run_trial(cfg: RunConfig, seed: int, trace: bool = False, channel=None) -> TrialResult:
    """Run one trial of ``cfg`` with ``seed`` (deterministic except decision runtimes)."""
    return TrialRunner(cfg, seed, trace=trace, channel=channel).run()
