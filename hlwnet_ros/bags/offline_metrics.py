"""``hlwnet replay --check``: recompute a run's metrics from its bag alone and compare.

The keys are those of ``hlwnet simulate``'s JSON (:func:`hlwnet_ros.engine.trials.summarize`)
for one trial, computed the way the engine computes them (MODEL.md section 3):

* ``throughput_mbps``: mean over the run's steps (``n_steps`` of the run configuration in
  the ``Topology``; a step whose ``StepThroughput`` is missing counts as zero, as in the
  engine) of the summed UE throughput; ``per_ue_throughput_mbps``: each UE's mean;
* ``satisfaction``: mean over steps and UEs of min(throughput / rate, 1) (rates from the
  ``NetworkSnapshot``, else the ``ChannelState`` messages);
* ``handovers`` ``{hho, vho, total}``: ``HandoverEvent`` messages of kind HHO/VHO after
  which the UE is at the target (outcome completed or release failed), as the recorder
  counts them; a bag without that topic uses the host changes between consecutive steps of
  ``StepThroughput.association`` instead; ``handovers_per_ue_per_s`` = total / (N T dt);
* ``lb_executions_per_ue`` (``_per_s``): per-UE decisions / N (/ (N T dt)), counted from the
  controller's ``HostAssignment`` messages (N decisions each) when there are any, else one
  per ``UeFeedback`` message;
* ``mean_update_interval_s``: the feedback's ``next_interval_s`` rounded to whole steps
  (at least one) as the engine's scheduler books them, or the controller's interval (from
  the run configuration, else the spacing of the assignments);
* ``decision_runtime_s`` ``{median, p99}``: of the ``decision_runtime_s`` the feedback (or
  the assignments) carry;
* ``lost_messages``, ``lost_messages_by_topic`` (:mod:`.loss`), ``messages``,
  ``messages_by_topic`` (the bag's counts).

Reported, never compared: ``association_changes`` (host changes between recorded steps, a
cross-check of the handover events) and ``malformed_messages``.
"""

import json
import math
from dataclasses import dataclass, field

import numpy as np

from hlwnet_ros.bags import layout
from hlwnet_ros.bags.loss import SeqTracker
from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.bags.schemas import real_type
from hlwnet_ros.bags.run_record import KIND_HHO, KIND_VHO, from_bag
from hlwnet_ros.errors import BagError

REQUIRED = ('throughput_mbps', 'per_ue_throughput_mbps', 'satisfaction', 'handovers')
"""Keys ``summary.json`` must have for a check to mean anything."""

OPTIONAL = ('handovers_per_ue_per_s', 'lb_executions_per_ue', 'lb_executions_per_ue_per_s',
            'mean_update_interval_s', 'decision_runtime_s', 'lost_messages',
            'lost_messages_by_topic', 'messages', 'messages_by_topic')
"""Keys compared when ``summary.json`` has them."""

MOVED = (0, 3)
"""HandoverEvent outcomes after which the UE is at the target (completed, release failed)."""

MAX_LINES_PER_KEY = 6
"""Differences listed per top-level key (``messages_by_topic`` can have hundreds)."""

REL_TOL = ABS_TOL = 1e-9
"""Float tolerance: summation order may differ between the recorder and this check."""


def metrics_from_record(record, interval_s=None) -> dict:
    """The engine-style metrics of a :class:`~.run_record.RunRecord`."""
    n_steps, n_ues = record.throughput.shape
    per_ue_s = n_ues * n_steps * record.step_s
    out = {'throughput_mbps': float(record.throughput.sum(axis=1).mean()),
           'per_ue_throughput_mbps': record.throughput.mean(axis=0).tolist(),
           'satisfaction': _satisfaction(record)}
    moves = record.association_handovers()
    changed_hho = sum(1 for m in moves if m[4] == 'hho')
    changes = {'hho': changed_hho, 'vho': len(moves) - changed_hho, 'total': len(moves)}
    if record.has_handover_topic:
        moved = [e for e in record.handover_events if e[5] in MOVED]
        hho = sum(1 for e in moved if e[4] == KIND_HHO)
        vho = sum(1 for e in moved if e[4] == KIND_VHO)
    else:
        hho, vho = changes['hho'], changes['vho']
    out['handovers'] = {'hho': hho, 'vho': vho, 'total': hho + vho}
    out['handovers_per_ue_per_s'] = (hho + vho) / per_ue_s
    decisions = record.assignment_decisions or len(record.feedback_intervals_s)
    out['lb_executions_per_ue'] = decisions / n_ues
    out['lb_executions_per_ue_per_s'] = decisions / per_ue_s
    out['mean_update_interval_s'] = _mean_interval(record, interval_s)
    from hlwnet_ros.engine.metrics import runtime_summary
    out['decision_runtime_s'] = runtime_summary(
        record.assignment_runtimes_s if record.assignment_decisions
        else record.feedback_runtimes_s)
    out['association_changes'] = changes
    out['malformed_messages'] = int(sum(record.malformed.values()))
    return out


def _satisfaction(record):
    if record.rates is None:
        return None
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.minimum(record.throughput / record.rates, 1.0)
    return float(np.mean(ratio))


def _mean_interval(record, interval_s):
    from hlwnet_ros.engine.scheduler import round_steps
    if record.assignment_decisions:
        if interval_s is not None:
            steps = max(1, int(round_steps(interval_s, record.step_s)))
        elif len(record.assignment_steps) > 1:
            steps = int(np.diff(np.sort(record.assignment_steps)).min())
        else:
            return None
        count = len(record.assignment_steps) * record.n_ues
        return float(count * steps * record.step_s / count)  # the engine's sum / count
    booked = record.feedback_intervals_s
    if booked.size == 0:
        return None
    steps = np.maximum(1, round_steps(booked, record.step_s))
    return float(steps.sum() * record.step_s / steps.size)


def offline_metrics(path) -> dict:
    """Every metric of :mod:`this module <.offline_metrics>` from the bag at ``path``."""
    with BagReader(path) as bag:
        tracker = SeqTracker(bag.registry)
        counts = {}
        for t in bag.topics():
            tracker.add_topic(t.name, real_type(bag.registry, t.type))
            counts[t.name] = t.count
        record = from_bag(bag, observe=tracker.observe)
    out = metrics_from_record(record, record.run_config.get('interval_s'))
    out.update(tracker.report())
    out['messages'] = sum(counts.values())
    out['messages_by_topic'] = dict(sorted(counts.items()))
    return out


@dataclass
class CheckResult:
    """Outcome of comparing the offline metrics with ``summary.json``."""

    differences: list = field(default_factory=list)
    """One line per differing key: ``key: summary X, bag Y``."""
    compared: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    """Optional keys ``summary.json`` lacks."""
    offline: dict = field(default_factory=dict)

    @property
    def equal(self) -> bool:
        """No difference."""
        return not self.differences


def compare(summary: dict, offline: dict) -> CheckResult:
    """Compare ``summary.json`` with the offline metrics, naming each differing key."""
    result = CheckResult(offline=offline)
    for key in REQUIRED + OPTIONAL:
        if key not in summary:
            if key in REQUIRED:
                result.differences.append(f'{key}: missing from summary.json')
            else:
                result.skipped.append(key)
            continue
        result.compared.append(key)
        result.differences.extend(_diff(key, summary[key], offline.get(key)))
    return result


def _diff(key, want, got):
    """Lines naming where ``want`` (summary) and ``got`` (bag) differ."""
    if isinstance(want, dict) and isinstance(got, dict):
        lines = []
        for sub in sorted(set(want) | set(got), key=str):
            lines.extend(_diff(f'{key}.{sub}', want.get(sub), got.get(sub)))
        if len(lines) > MAX_LINES_PER_KEY:
            more = len(lines) - MAX_LINES_PER_KEY + 1
            lines = lines[:MAX_LINES_PER_KEY - 1] + [f'{key}: {more} more entries differ']
        return lines
    if isinstance(want, list) and isinstance(got, list):
        if len(want) != len(got):
            return [f'{key}: summary has {len(want)} values, bag {len(got)}']
        bad = [i for i, (a, b) in enumerate(zip(want, got)) if not _same(a, b)]
        if bad:
            i = bad[0]
            return [f'{key}[{i}]: summary {want[i]!r}, bag {got[i]!r} '
                    f'({len(bad)} of {len(want)} values differ)']
        return []
    return [] if _same(want, got) else [f'{key}: summary {want!r}, bag {got!r}']


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, bool) or isinstance(b, bool):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return math.isclose(a, b, rel_tol=REL_TOL, abs_tol=ABS_TOL)
    return a == b


def check_bag(path, summary_path=None) -> CheckResult:
    """Recompute the metrics of the bag at ``path`` and compare with its summary.json.

    Raises:
        BagError: no readable bag, or no ``summary.json`` beside it (and none given).
    """
    folder, _ = layout.resolve(path)
    summary_path = summary_path or layout.summary_path(folder)
    if summary_path is None:
        raise BagError(f'no {layout.SUMMARY_FILE} in {folder}; pass --summary PATH')
    try:
        summary = json.loads(open(summary_path).read())
    except (OSError, ValueError) as exc:
        raise BagError(f'cannot read {summary_path}: {exc}') from None
    if not isinstance(summary, dict):
        raise BagError(f'{summary_path} does not hold a JSON object')
    return compare(summary, offline_metrics(folder))
