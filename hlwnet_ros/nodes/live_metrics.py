"""The run's metrics computed from the graph's messages, as the engine computes them.

:class:`LiveMetrics` feeds the engine's own :class:`~hlwnet_ros.engine.metrics.Metrics`
accumulator: per-step throughput from ``StepThroughput``, decisions and update intervals
from ``UeFeedback`` (or, for a controller-run policy, one ``HostAssignment`` per round, as
the engine books one decision for all UEs), handovers from ``HandoverEvent`` (horizontal and
vertical ones that moved the UE; initial associations are not handovers). So the summary
has exactly the keys and the meaning of ``hlwnet simulate``'s JSON. It also counts what
only a graph has: feedback messages, handover signalling latency, sequence gaps, and which
nodes stopped reporting.
"""

import numpy as np

from hlwnet_ros.engine.metrics import Metrics
from hlwnet_ros.engine.scheduler import round_steps
from hlwnet_ros.nodes.signalling_latency import SignallingLatency

MOVED = (0, 3)
"""HandoverEvent outcomes after which the UE is at the target (completed, release failed)."""
KIND_HHO, KIND_VHO = 1, 2


class LiveMetrics:
    """Accumulates one graph run.

    Args:
        cfg: the run's :class:`~hlwnet_ros.engine.run_config.RunConfig`.
        controlled: decisions come from ``HostAssignment`` (lb_controller), not feedback.
    """

    def __init__(self, cfg, controlled: bool):
        self.cfg = cfg
        self.controlled = controlled
        self.n_ues, self.n_steps, self.step_s = cfg.ues, cfg.n_steps, cfg.scenario.step_s
        self.metrics = Metrics(self.n_ues, self.n_steps, self.step_s, np.ones(self.n_ues))
        self.rates_known = False
        self.steps_seen = np.zeros(self.n_steps, dtype=bool)
        self.last_assoc = {}
        self.association_changes = 0
        self.moves_recorded = 0
        self.rejected = 0
        self.events = 0
        self.latencies_ms = []
        self.signalling = SignallingLatency()
        self.feedback = 0
        self.feedback_next = np.zeros(self.n_ues, dtype=np.int64)
        self.feedback_of = np.zeros(self.n_ues, dtype=np.int64)
        """UeFeedback messages received per UE."""
        self.feedback_announced = np.zeros(self.n_ues, dtype=np.int64)
        """UeFeedback messages each UE says it has sent (its latest StepDone)."""
        self.last_done = {}
        self.lost_messages = 0
        self._last_seq = {}

    # --- inputs ------------------------------------------------------------------------
    def set_rates(self, rates_mbps) -> None:
        """The UEs' data-rate requirements (for satisfaction), once."""
        self.metrics.rates_mbps = np.asarray(rates_mbps, dtype=float)
        self.rates_known = True

    def count_seq(self, topic: str, sender, seq: int) -> None:
        """Count sequence gaps per (topic, sender): a gap is a lost message."""
        key = (topic, sender)
        last = self._last_seq.get(key)
        if last is not None and seq > last + 1:
            self.lost_messages += seq - last - 1
        self._last_seq[key] = max(seq, last or 0)

    def on_throughput(self, msg) -> None:
        """One served step."""
        n = int(msg.step)
        if not 0 <= n < self.n_steps or self.steps_seen[n]:
            return
        self.steps_seen[n] = True
        assoc = np.asarray(msg.association, dtype=np.int64)
        self.metrics.record_step(n, np.asarray(msg.throughput_mbps, dtype=float), assoc, None)
        # one reliable writer: steps arrive in order, so n - 1 came just before
        prev = self.last_assoc.pop(n - 1, None)
        if prev is not None:
            self.association_changes += int(np.count_nonzero(prev != assoc))
        self.last_assoc[n] = assoc

    def on_feedback(self, msg) -> None:
        """One UE update: a decision (unless the controller decided) and its interval."""
        self.feedback += 1
        k = int(msg.ue_id)
        self.feedback_of[k] += 1
        steps = self._interval_steps(msg.next_interval_s)
        self.feedback_next[k] = max(self.feedback_next[k], int(msg.step) + steps)
        if not self.controlled:
            self.metrics.record_decision(1, float(msg.decision_runtime_s), np.array([steps]))

    def on_assignment(self, msg) -> None:
        """One controller round: a decision for every UE."""
        steps = np.full(self.n_ues, self.cfg.interval_steps, dtype=np.int64)
        self.metrics.record_decision(self.n_ues, float(msg.decision_runtime_s), steps)

    def on_event(self, msg) -> None:
        """One handover attempt."""
        self.events += 1
        if msg.outcome == 1:
            self.rejected += 1
        if msg.outcome in MOVED and msg.kind in (KIND_HHO, KIND_VHO):
            self.metrics.record_handovers(int(msg.kind == KIND_HHO), int(msg.kind == KIND_VHO))
            self.moves_recorded += 1
        self.signalling.add(msg)
        sent = _ns(msg.request_sent)
        back = _ns(msg.response_received)
        if sent and back >= sent:
            self.latencies_ms.append((back - sent) / 1e6)

    def expect_feedback(self, ue: int, sent: int) -> None:
        """UE ``ue`` has published ``sent`` feedback messages so far (from its StepDone).

        Topics are not ordered against each other: a StepDone can arrive before the
        feedback the UE published just before it (seen on Fast DDS at the last steps).
        """
        if 0 <= ue < self.n_ues:
            self.feedback_announced[ue] = max(self.feedback_announced[ue], sent)

    def on_done(self, node: str, step: int) -> None:
        """A node reported a step (StepDone or ApState)."""
        self.last_done[node] = max(step, self.last_done.get(node, -1))

    def _interval_steps(self, interval_s) -> int:
        if self.cfg.interval_steps is not None:
            return self.cfg.interval_steps
        return int(max(1, round_steps(interval_s, self.step_s)))

    # --- progress ------------------------------------------------------------------------
    def missing(self, lost=(), realtime: bool = False) -> list:
        """What is still expected before the run's record is complete (readable strings).

        In realtime only the steps and the rates are: an agent that skipped steps may not
        have reported an update covering the end, and a UE's first association can show
        in the throughput's association before its (initial, not counted) event.
        """
        out = []
        if not self.steps_seen.all():
            out.append(f'throughput of {int((~self.steps_seen).sum())} step(s)')
        if not self.rates_known:
            out.append('the data rates (a snapshot)')
        if realtime:
            return out
        late = [k for k in range(self.n_ues)
                if (self.feedback_next[k] < self.n_steps
                    or self.feedback_of[k] < self.feedback_announced[k])
                and f'ue_{k}' not in lost]
        if late:
            out.append(f'feedback of UEs {late[:8]}')
        if self.moves_recorded < self.association_changes:
            out.append(f'{self.association_changes - self.moves_recorded} handover event(s)')
        return out

    def lost_nodes(self, expected) -> dict:
        """``{node: last step reported}`` of the ``expected`` nodes that stopped early."""
        last = self.n_steps - 1
        return {node: self.last_done.get(node, -1) for node in expected
                if self.last_done.get(node, -1) < last}

    def steps_recorded(self) -> int:
        """Steps whose throughput arrived."""
        return int(self.steps_seen.sum())

    def result(self):
        """The engine's :class:`~hlwnet_ros.engine.metrics.TrialResult` of what arrived."""
        return self.metrics.result(self.cfg.seed)

    def running_summary(self) -> dict:
        """Scalars for the ``Metrics`` message (means over the steps received so far)."""
        seen = self.steps_seen
        thr = self.metrics.throughput[seen]
        per_ue = thr.mean(axis=0) if len(thr) else np.zeros(self.n_ues)
        sat = np.minimum(thr / self.metrics.rates_mbps, 1.0) if len(thr) else np.zeros(1)
        jain = (per_ue.sum() ** 2 / (len(per_ue) * (per_ue ** 2).sum())
                if (per_ue ** 2).sum() > 0 else 0.0)
        lat = np.asarray(self.latencies_ms)
        m = self.metrics
        intervals = m.interval_sum_steps * self.step_s / m.interval_count \
            if m.interval_count else 0.0
        return {
            'network_throughput_mbps': float(thr.sum(axis=1).mean()) if len(thr) else 0.0,
            'mean_ue_throughput_mbps': float(thr.mean()) if len(thr) else 0.0,
            'mean_satisfaction': float(sat.mean()), 'jain_fairness': float(jain),
            'handovers': m.hho + m.vho, 'horizontal_handovers': m.hho,
            'vertical_handovers': m.vho, 'rejected_handovers': self.rejected,
            'feedback_messages': self.feedback, 'mean_update_interval_s': float(intervals),
            'handover_latency_p50_ms': float(np.percentile(lat, 50)) if lat.size else 0.0,
            'handover_latency_p99_ms': float(np.percentile(lat, 99)) if lat.size else 0.0,
            'lost_messages': self.lost_messages,
        }


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
