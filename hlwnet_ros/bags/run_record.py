"""One run as arrays, from a bag or from a ``hlwnet simulate --trace`` file.

The offline metrics (``hlwnet replay --check``) and the pictures (``hlwnet plot``) both
work on a :class:`RunRecord`: per-step throughput and association, rates, positions, the AP
layout, the UE feedback and controller decisions, and the handover events. From a bag the
messages are picked by *type*, so remapped topic names do not matter; a message that fails
:func:`~hlwnet_ros.middleware.validation.check_message` (NaN, wrong sizes, unknown ids) or
cannot be decoded is skipped and counted in :attr:`RunRecord.malformed`.
"""

import json
from collections import Counter
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from hlwnet_ros.errors import BagError

PKG = 'hlwnet_msgs/msg/'
THROUGHPUT, SNAPSHOT, TOPOLOGY = PKG + 'StepThroughput', PKG + 'NetworkSnapshot', \
    PKG + 'Topology'
FEEDBACK, ASSIGNMENT, HANDOVER = PKG + 'UeFeedback', PKG + 'HostAssignment', \
    PKG + 'HandoverEvent'
CHANNEL_STATE = PKG + 'ChannelState'
USED_TYPES = (THROUGHPUT, SNAPSHOT, TOPOLOGY, FEEDBACK, ASSIGNMENT, HANDOVER, CHANNEL_STATE)

KIND_HHO, KIND_VHO = 1, 2
OUTCOME_COMPLETED = 0
WIFI_TYPE = 4


@dataclass
class RunRecord:
    """Per-step arrays of one run (T steps, N UEs, A APs)."""

    step_s: float
    steps: np.ndarray
    """(T,) simulation step indices, ascending."""
    throughput: np.ndarray
    """(T, N) delivered throughput, Mbps."""
    association: np.ndarray
    """(T, N) host AP used for each step (-1 = none)."""
    ap_positions: np.ndarray
    """(A, 3) metres."""
    ap_types: np.ndarray
    """(A,) AP types 1..4 (4 = WiFi)."""
    room_m: tuple
    """(length, width) of the room, metres."""
    rates: Optional[np.ndarray] = None
    """(T, N) data-rate requirements, Mbps."""
    positions: Optional[np.ndarray] = None
    """(T, N, 2) metres."""
    recorded: Optional[np.ndarray] = None
    """(T,) True for the steps whose throughput is in the record (missing steps count as
    zero throughput, as in the engine's means); ``None``: all."""
    feedback_intervals_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """``next_interval_s`` of every UE feedback message."""
    feedback_runtimes_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """``decision_runtime_s`` of every UE feedback message."""
    assignment_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    """Step of every controller HostAssignment message."""
    assignment_runtimes_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    assignment_decisions: int = 0
    """Per-UE decisions carried by controller HostAssignment messages."""
    has_handover_topic: bool = False
    """The record has a HandoverEvent topic (possibly empty)."""
    handover_events: list = field(default_factory=list)
    """``(step, ue, from_ap, to_ap, kind, outcome)`` of every HandoverEvent."""
    run_config: dict = field(default_factory=dict)
    malformed: dict = field(default_factory=dict)
    """``{topic: messages skipped}`` (undecodable or failing validation)."""
    source: str = ''

    @property
    def n_ues(self) -> int:
        """Number of UEs."""
        return self.throughput.shape[1]

    @property
    def time_s(self) -> np.ndarray:
        """(T,) simulation time of each step, seconds."""
        return self.steps * self.step_s

    @property
    def is_lifi(self) -> np.ndarray:
        """(A,) True for LiFi APs."""
        return self.ap_types != WIFI_TYPE

    def association_handovers(self):
        """``(step, ue, old, new, 'hho' | 'vho')`` for each host change between two steps."""
        out = []
        lifi = self.is_lifi
        ok = np.ones(len(self.steps), bool) if self.recorded is None else self.recorded
        for k in range(1, len(self.steps)):
            if not (ok[k] and ok[k - 1]):
                continue
            old, new = self.association[k - 1], self.association[k]
            for ue in np.flatnonzero((old >= 0) & (new >= 0) & (old != new)):
                kind = 'hho' if lifi[old[ue]] and lifi[new[ue]] else 'vho'
                out.append((int(self.steps[k]), int(ue), int(old[ue]), int(new[ue]), kind))
        return out


# --- from a bag ---------------------------------------------------------------------------
def from_bag(bag, observe=None) -> RunRecord:
    """The :class:`RunRecord` of an open :class:`~hlwnet_ros.bags.reader.BagReader`.

    Args:
        bag: the open bag.
        observe: optional ``observe(topic, data)`` called for *every* message (one pass).
    """
    from hlwnet_ros.middleware.cdr import CdrError
    from hlwnet_ros.middleware.validation import check_message
    counts = Counter()
    by_type = {}
    for t in bag.topics():
        by_type.setdefault(t.type, []).append(t.name)
        counts[t.type] += t.count
    used = set(USED_TYPES)
    if counts[SNAPSHOT] >= counts[THROUGHPUT]:
        used.discard(CHANNEL_STATE)  # the snapshots carry rates and positions already
    wanted = {name for typ in used for name in by_type.get(typ, [])}
    topo = None
    rows = {typ: [] for typ in USED_TYPES}
    malformed = Counter()
    for topic, typename, _, data in bag.raw_messages(None if observe else wanted,
                                                     order='file'):
        if observe is not None:
            observe(topic, data)
            if topic not in wanted:
                continue
        try:
            msg = bag.decode(typename, data)
        except (CdrError, ValueError):
            malformed[topic] += 1
            continue
        sizes = {} if topo is None else {'n_ues': topo.n_ues, 'n_aps': topo.n_aps}
        if check_message(msg, **sizes) is not None:
            malformed[topic] += 1
            continue
        if typename == TOPOLOGY and topo is None:
            topo = msg
        rows[typename].append(msg)
    if topo is None:
        raise BagError(f'{bag.folder}: no {TOPOLOGY} message; cannot rebuild the run')
    record = _assemble(topo, rows, dict(malformed), str(bag.folder))
    record.has_handover_topic = HANDOVER in by_type
    return record


def _per_step(msgs):
    """``{step: msg}`` keeping the first message of each step."""
    out = {}
    for m in msgs:
        out.setdefault(int(m.step), m)
    return out


def _run_json(topo):
    try:
        run = json.loads(topo.run_json) if topo.run_json else {}
    except ValueError:
        return {}
    return run if isinstance(run, dict) else {}


def _assemble(topo, rows, malformed, source):
    thr = _per_step(rows[THROUGHPUT])
    if not thr:
        raise BagError(f'{source}: no {THROUGHPUT} messages; cannot rebuild the run')
    run = _run_json(topo)
    n_ues = int(topo.n_ues)
    n_steps = max(int(run.get('n_steps') or 0), max(thr) + 1)
    steps = np.arange(n_steps, dtype=np.int64)
    recorded = np.array([int(s) in thr for s in steps])
    throughput = np.zeros((n_steps, n_ues))
    association = np.full((n_steps, n_ues), -1, dtype=np.int64)
    for s, m in thr.items():
        throughput[s] = np.asarray(m.throughput_mbps, float)
        association[s] = np.asarray(m.association, np.int64)
    rates, positions = _rates_positions(steps, n_ues, rows)
    return RunRecord(
        step_s=float(topo.step_s), steps=steps, throughput=throughput,
        association=association,
        ap_positions=np.asarray(topo.ap_positions_m, float).reshape(-1, 3),
        ap_types=np.asarray(topo.ap_types, np.int64),
        room_m=(float(topo.room_length_m), float(topo.room_width_m)),
        rates=rates, positions=positions, recorded=None if recorded.all() else recorded,
        feedback_intervals_s=np.array([m.next_interval_s for m in rows[FEEDBACK]], float),
        feedback_runtimes_s=np.array([_runtime(m) for m in rows[FEEDBACK]], float),
        assignment_steps=np.array([m.step for m in rows[ASSIGNMENT]], np.int64),
        assignment_runtimes_s=np.array([m.decision_runtime_s for m in rows[ASSIGNMENT]],
                                       float),
        assignment_decisions=int(sum(m.n_ues for m in rows[ASSIGNMENT])),
        handover_events=[(int(m.step), int(m.ue_id), int(m.from_ap), int(m.to_ap),
                          int(m.kind), int(m.outcome)) for m in rows[HANDOVER]],
        run_config=run, malformed=malformed, source=source)


def _runtime(msg):
    # older bags: UeFeedback without decision_runtime_s
    return float(getattr(msg, 'decision_runtime_s', 0.0))


def _rates_positions(steps, n_ues, rows):
    """(T, N) rates and (T, N, 2) positions from snapshots, else from channel states.

    Steps without a message hold the nearest earlier known value (rates are fixed per run).
    """
    snaps = _per_step(rows[SNAPSHOT])
    if snaps:
        rates = np.full((len(steps), n_ues), np.nan)
        pos = np.full((len(steps), n_ues, 2), np.nan)
        for s, m in snaps.items():
            if 0 <= s < len(steps):
                rates[s] = np.asarray(m.rates_mbps, float)
                pos[s] = np.asarray(m.positions_m, float).reshape(n_ues, 2)
        return _fill_forward(rates), pos
    states = {}
    for m in rows[CHANNEL_STATE]:
        states.setdefault((int(m.step), int(m.ue_id)), m)
    if not states:
        return None, None
    index = {int(s): k for k, s in enumerate(steps)}
    rates = np.full((len(steps), n_ues), np.nan)
    pos = np.full((len(steps), n_ues, 2), np.nan)
    for (step, ue), m in states.items():
        k = index.get(step)
        if k is not None and 0 <= ue < n_ues:
            rates[k, ue] = m.rate_mbps
            pos[k, ue] = (m.x_m, m.y_m)
    return _fill_forward(rates), pos


def _fill_forward(values):
    """Fill the NaN rows of each column with its last known value (else the first one)."""
    out = values.copy()
    for col in range(out.shape[1]):
        known = np.flatnonzero(np.isfinite(out[:, col]))
        if known.size == 0:
            continue
        idx = np.maximum.accumulate(np.where(np.isfinite(out[:, col]),
                                             np.arange(len(out)), known[0]))
        out[:, col] = out[idx, col]
    return out


# --- from a trace -------------------------------------------------------------------------
def from_trace(path, trial=0) -> RunRecord:
    """The :class:`RunRecord` of trial ``trial`` of a ``hlwnet simulate --trace`` file."""
    from hlwnet_ros.engine.trace import read_trace
    from hlwnet_ros.errors import ConfigError
    from hlwnet_ros.physics import geometry
    try:
        trace = read_trace(str(path))
    except (OSError, ValueError, KeyError) as exc:
        raise BagError(f'{path} is not a trace written by `hlwnet simulate --trace`: {exc}') \
            from None
    n_trials = trace['association'].shape[0]
    if not 0 <= trial < n_trials:
        raise ConfigError(f'--trial must be in [0, {n_trials - 1}]; got {trial}')
    sc = _scenario(trace['config'])
    step_s = float(trace['config'].get('step_s', sc.step_s))
    n_steps = trace['association'].shape[1]
    rates = np.broadcast_to(trace['rates_mbps'][trial], trace['throughput_mbps'][trial].shape)
    return RunRecord(
        step_s=step_s, steps=np.arange(n_steps, dtype=np.int64),
        throughput=np.asarray(trace['throughput_mbps'][trial], float),
        association=np.asarray(trace['association'][trial], np.int64),
        ap_positions=geometry.ap_positions(sc), ap_types=geometry.ap_types(sc),
        room_m=(sc.room_length_m, sc.room_width_m), rates=np.array(rates),
        positions=np.asarray(trace['positions'][trial], float),
        run_config=trace['config'], source=str(path))


def _scenario(config):
    import dataclasses
    from hlwnet_ros.scenario import Scenario
    fields = {f.name for f in dataclasses.fields(Scenario)}
    values = {k: v for k, v in (config.get('scenario') or {}).items() if k in fields}
    return Scenario(**values)
