"""One MSNN label trace: a room of RWP UEs, ATCNN hosts, and labels at every t0 (§8.2).

A trace is a fresh room of ``cfg.n_ues`` UEs moving by random waypoint with a new speed per
leg (``rwp_speed = 'per-leg'``) and rates drawn as in the scenario. Every
``cfg.t0_spacing_s`` of the trace is a reference instant t0: the host decider (ATCNN) gives
every UE's host at t0, and each UE becomes a sample whose AP type is that host's type and
whose features (:mod:`msnn_features`) are taken at t0 against that host. Its label follows
from the next 2 s of the trace by the configured criterion (:mod:`msnn_labels`):

* ``paper``: ATCNN re-runs every 10 ms for every UE (the ideal arm, shared by all targets
  of the trace); each target's stale arm holds only its own host;
* ``ji2024``: ATCNN runs at t0 only; every UE holds its host of t0.

The velocity feature is the mobility model's velocity at t0, i.e. what the engine's
observation carries at a decision.
"""

import numpy as np

from hlwnet_ros.learning import msnn_labels
from hlwnet_ros.learning.msnn_features import msnn_features
from hlwnet_ros.mobility import make_mobility
from hlwnet_ros.network.allocation import ue_throughput
from hlwnet_ros.physics import geometry
from hlwnet_ros.physics.capacity import capacity_mbps
from hlwnet_ros.physics.channel import make_channel
from hlwnet_ros.traffic import draw_rates

#: Columns of a trace (and of ``msnn_labels.npz``).
COLUMNS = ('sinr_db', 'theta_rad', 'speed_mps', 'ap_type', 'host', 'label_s', 'trace',
           't0_s', 'ue', 'rate_mbps', 'thr_t0_mbps', 'host_load')


class TraceContext:
    """Per-process resources: channel, host decider, AP layout (forked workers inherit it)."""

    def __init__(self, cfg, decide_all=None):
        """Build the channel and load ATCNN.

        Args:
            cfg: the dataset configuration.
            decide_all: ``f(sinr_db (N, A), rates (N,)) -> hosts (N,)``; default the ATCNN
                of ``cfg`` (tests inject hand-made deciders).
        """
        self.scenario = cfg.scenario.replace(rwp_speed='per-leg')
        self.channel = make_channel(self.scenario)
        if decide_all is None:
            from hlwnet_ros.learning.atcnn_inference import AtcnnModel
            decide_all = AtcnnModel.load(cfg.resolved_atcnn_path(), cfg.scenario).decide_all
        self.decide_all = decide_all
        self.ap_xy = geometry.ap_positions(self.scenario)[:, :2]
        self.ap_types = geometry.ap_types(self.scenario)


def label_trace(cfg, index: int, ctx: TraceContext) -> dict:
    """Simulate trace ``index`` and label every UE at every reference instant.

    Args:
        cfg: the :class:`~hlwnet_ros.learning.msnn_dataset.MsnnDatasetConfig`.
        index: trace number (its seed is ``SeedSequence([cfg.seed, index])``).
        ctx: the channel, host decider and AP layout to use.

    Returns:
        dict of the :data:`COLUMNS`, one row per (t0, UE).
    """
    sc = ctx.scenario
    rng_mobility, rng_traffic = (np.random.default_rng(s) for s in
                                 np.random.SeedSequence([cfg.seed, index]).spawn(2))
    mobility = make_mobility('rwp', sc, cfg.n_ues, rng_mobility, speed_range=cfg.speed_range)
    rates = draw_rates(sc, cfg.n_ues, rng_traffic)
    n_grid = msnn_labels.grid_steps(msnn_labels.MAX_INTERVAL_S, sc.step_s)
    spacing = max(1, int(round(cfg.t0_spacing_s / sc.step_s)))
    t0_steps = np.arange(0, int(round(cfg.trace_s / sc.step_s)), spacing)
    n_steps = int(t0_steps[-1]) + n_grid + 1
    every_step = cfg.criterion == 'paper'
    capacity = np.empty((n_steps, cfg.n_ues, sc.n_aps))
    hosts = np.full((n_steps, cfg.n_ues), -1, dtype=np.int64)
    rows = []
    is_t0 = np.zeros(n_steps, dtype=bool)
    is_t0[t0_steps] = True
    for s in range(n_steps):
        sinr = ctx.channel.sinr_db(mobility.positions)
        capacity[s] = capacity_mbps(sinr, sc)
        if every_step or is_t0[s]:
            hosts[s] = ctx.decide_all(sinr, rates)
        if is_t0[s]:
            per_target = _per_target_hosts(cfg, ctx, sinr, rates)
            own = hosts[s] if per_target is None else np.diag(per_target).copy()
            feats = msnn_features(sinr, mobility.positions, mobility.velocities, own,
                                  ctx.ap_xy)
            rows.append((s, feats, own, per_target))
        mobility.step()
    out = {name: [] for name in COLUMNS}
    for s, feats, own, per_target in rows:
        if per_target is None:
            labels, thr0 = _window_labels(cfg, capacity[s:s + n_grid + 1], rates,
                                          hosts[s:s + n_grid], hosts[s])
            load = np.bincount(hosts[s], minlength=sc.n_aps)[hosts[s]]
            own_rates = rates
        else:
            labels, thr0, load = _target_rate_labels(cfg, capacity[s:s + n_grid + 1], rates,
                                                     per_target)
            own_rates = np.full(len(rates), cfg.target_rate_mbps)
        _append(out, feats, ctx.ap_types[own], own, labels, index, s * sc.step_s, own_rates,
                thr0, load)
    return {name: np.concatenate(values) for name, values in out.items()}


def _per_target_hosts(cfg, ctx, sinr, rates):
    """With a target rate: (N, N) hosts of every UE when UE j (row j) requires it; else None.

    The authors' final label set fixes the labelled UE's requirement (50 Mbps) while the
    others keep theirs; every UE here is labelled in turn, so the association at t0 is
    decided once per target, with that UE's requirement replaced.
    """
    if cfg.target_rate_mbps is None:
        return None
    out = np.empty((len(rates), len(rates)), dtype=np.int64)
    for j in range(len(rates)):
        own = rates.copy()
        own[j] = cfg.target_rate_mbps
        out[j] = ctx.decide_all(sinr, own)
    return out


def _target_rate_labels(cfg, capacity, rates, per_target):
    """ji2024 labels, throughput at t0 and host load of each UE as the target in turn."""
    sc = cfg.scenario
    n = len(rates)
    labels, thr0, load = np.empty(n), np.empty(n), np.empty(n, dtype=np.int64)

    def throughput(assoc, cap, r):
        return ue_throughput(assoc, cap, r, sc)

    for j in range(n):
        own = rates.copy()
        own[j] = cfg.target_rate_mbps
        held = msnn_labels.held_throughput(capacity, own, per_target[j], throughput)[j:j + 1]
        labels[j] = msnn_labels.ji2024_labels(held, degradation=cfg.degradation,
                                              step_s=sc.step_s)[0]
        thr0[j] = held[0, 0]
        load[j] = int(np.sum(per_target[j] == per_target[j, j]))
    return labels, thr0, load


def _window_labels(cfg, capacity, rates, ideal_hosts, hosts0):
    """Labels (N,) and throughput at t0 (N,) of every UE for one reference instant."""
    sc = cfg.scenario
    targets = np.arange(len(rates))

    def throughput(assoc, cap, r):
        return ue_throughput(assoc, cap, r, sc)

    if cfg.criterion == 'ji2024':
        held = msnn_labels.held_throughput(capacity, rates, hosts0, throughput)
        return msnn_labels.ji2024_labels(held, degradation=cfg.degradation,
                                         step_s=sc.step_s), held[:, 0]
    cap = capacity[:len(ideal_hosts)]
    if sc.allocation == 'equal':
        stale, ideal = msnn_labels.paper_arms(cap, rates, ideal_hosts, targets)
    else:
        stale, ideal = msnn_labels.paper_arms_general(cap, rates, ideal_hosts, targets,
                                                      throughput)
    labels = msnn_labels.paper_labels(stale, ideal, degradation=cfg.degradation,
                                      step_s=sc.step_s, rule=cfg.paper_rule)
    return labels, ideal[:, 0]


def _append(out, feats, types, hosts, labels, index, t0_s, rates, thr0, load):
    n = len(hosts)
    values = {'sinr_db': feats[:, 0], 'theta_rad': feats[:, 1], 'speed_mps': feats[:, 2],
              'ap_type': types, 'host': hosts, 'label_s': labels,
              'trace': np.full(n, index), 't0_s': np.full(n, t0_s), 'ue': np.arange(n),
              'rate_mbps': rates, 'thr_t0_mbps': thr0, 'host_load': load}
    for name in COLUMNS:
        out[name].append(np.asarray(values[name]))
