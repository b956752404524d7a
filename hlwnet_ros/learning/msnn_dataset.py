"""MSNN label datasets: many labelled traces, sharded, parallel, balanced per AP type.

``hlwnet dataset msnn --per-type N --criterion paper|ji2024 --seed S --out DIR`` (MODEL.md
§8.2, §5). One *trace* (one shard, :mod:`msnn_traces`) is a room of ``--ues`` RWP UEs with
speeds U(0, 10] m/s per leg, labelled at every ``--t0-spacing`` seconds against ATCNN.

Traces run in parallel (``--workers``) and are kept in index order; each type keeps its
first ``N`` samples once the traces so far hold ``N`` of every type, so the result depends
only on the seed and the configuration. Shards are cached under ``DIR/shards/<key>/``,
keyed by the configuration and the ATCNN file's digest: a rerun with the same ATCNN reuses
them, a new ATCNN invalidates them. Output: ``DIR/msnn_labels.npz`` (columns below) and
``DIR/meta.json``.
"""

import dataclasses
import hashlib
import json
import multiprocessing
import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning import msnn_labels
from hlwnet_ros.learning.model_files import shipped_model_path
from hlwnet_ros.learning.msnn_traces import COLUMNS, TraceContext, label_trace
from hlwnet_ros.scenario import Scenario

__all__ = ['COLUMNS', 'MsnnDatasetConfig', 'TraceContext', 'add_dataset_arguments',
           'generate', 'label_trace', 'load_labels', 'run_dataset', 'save_labels']
LABELS_FILE = 'msnn_labels.npz'
META_FILE = 'meta.json'
#: Bumped when the label procedure changes (part of the shard key).
PROCEDURE_VERSION = 1


@dataclass(frozen=True)
class MsnnDatasetConfig:
    """Everything that determines an MSNN label dataset."""

    scenario: Scenario
    criterion: str = 'paper'
    """``paper`` (interval averages vs the ideal ATCNN) or ``ji2024`` (instantaneous)."""
    per_type: int = 2000
    """Samples kept per AP type (I..IV)."""
    seed: int = 0
    """Base seed; trace k uses ``SeedSequence([seed, k])``."""
    n_ues: int = 50
    """UEs per trace."""
    speed_range: tuple = (0.0, 10.0)
    """Per-leg speeds U(lo, hi] m/s."""
    trace_s: float = 10.0
    """Span of the reference instants t0 in one trace, seconds (the trace runs 2 s longer)."""
    t0_spacing_s: float = 1.0
    """Time between reference instants of one trace, seconds."""
    degradation: float = msnn_labels.DEGRADATION
    """Allowed throughput drop dG."""
    paper_rule: str = 'max'
    """``max`` (the paper's max{T}) or ``first`` (before the first violation)."""
    atcnn_path: Optional[str] = None
    """ATCNN model file; None = the shipped model of the scenario."""
    target_rate_mbps: Optional[float] = None
    """``ji2024`` only: the labelled UE's rate requirement, Mbps (the others keep the
    scenario's draw). The authors' final (July 2024) set fixes it at 50 Mbps, with the
    others ``clip(Gamma(1, 50), 10, 500)`` (MODEL.md section 4); None = the draw."""
    max_traces: int = 5000
    """Give up (ConfigError) if this many traces do not reach ``per_type`` of every type."""

    def validate(self) -> None:
        """Raise :class:`ConfigError` naming the flag of a bad value."""
        _require(self.criterion in msnn_labels.CRITERIA, '--criterion',
                 ' | '.join(msnn_labels.CRITERIA), self.criterion)
        _require(1 <= self.per_type <= 10 ** 6, '--per-type', '[1, 1000000]', self.per_type)
        _require(0 <= self.seed < 2 ** 63, '--seed', '[0, 2**63)', self.seed)
        _require(2 <= self.n_ues <= 100, '--ues', '[2, 100]', self.n_ues)
        if self.target_rate_mbps is not None:
            if self.criterion != 'ji2024':
                raise ConfigError('--target-rate is for --criterion ji2024 only (the paper '
                                  "criterion's ideal arm re-decides every step)")
            _require(0.0 < self.target_rate_mbps <= 1000.0, '--target-rate', '(0, 1000] Mbps',
                     self.target_rate_mbps)
        lo, hi = self.speed_range
        _require(0.0 <= lo < hi <= 50.0, '--speed-min/--speed-max',
                 '0 <= min < max <= 50 m/s', self.speed_range)
        step = self.scenario.step_s
        _require(step <= self.t0_spacing_s <= self.trace_s, '--t0-spacing',
                 f'[{step}, --trace-s]', self.t0_spacing_s)
        _require(0.0 < self.trace_s <= 3600.0, '--trace-s', '(0, 3600]', self.trace_s)
        _require(0.0 < self.degradation < 1.0, '--degradation', '(0, 1)', self.degradation)
        _require(self.paper_rule in ('max', 'first'), '--rule', 'max | first',
                 self.paper_rule)

    def resolved_atcnn_path(self) -> Path:
        """The ATCNN model file this dataset is labelled with."""
        if self.atcnn_path is not None:
            return Path(self.atcnn_path)
        return shipped_model_path('atcnn', self.scenario.name)

    def key(self) -> str:
        """Shard-cache key: the procedure, every setting but the sample count, the ATCNN."""
        fields = dataclasses.asdict(self)
        for name in ('per_type', 'max_traces', 'atcnn_path', 'scenario'):
            fields.pop(name)
        fields['scenario'] = self.scenario.to_dict()
        fields['atcnn_sha256'] = file_digest(self.resolved_atcnn_path())
        fields['procedure'] = PROCEDURE_VERSION
        text = json.dumps(fields, sort_keys=True, default=list)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _require(ok: bool, flag: str, allowed: str, value) -> None:
    if not ok:
        raise ConfigError(f'{flag} = {value!r} is out of range; allowed: {allowed}')


def file_digest(path) -> str:
    """SHA-256 of a file (``'missing'`` if it does not exist)."""
    path = Path(path)
    if not path.is_file():
        return 'missing'
    return hashlib.sha256(path.read_bytes()).hexdigest()


_CONTEXT = {}


def _context(cfg: MsnnDatasetConfig) -> TraceContext:
    key = (cfg.scenario, cfg.atcnn_path)
    if key not in _CONTEXT:
        _CONTEXT[key] = TraceContext(cfg)
    return _CONTEXT[key]


# --- many traces -------------------------------------------------------------------------
def _shard_worker(args):
    cfg, index, shard_dir = args
    path = Path(shard_dir) / f'trace_{index:05d}.npz'
    if path.is_file():
        try:
            with np.load(path) as data:
                return {name: data[name] for name in COLUMNS}
        except (OSError, ValueError, KeyError):
            pass  # a torn shard from an interrupted run: recompute it
    from threadpoolctl import threadpool_limits
    # One BLAS thread per worker: ATCNN's small matmuls run ~10x slower when BLAS threads
    # compete for the cores with the other workers.
    with threadpool_limits(limits=1):
        shard = label_trace(cfg, index, _context(cfg))
    tmp = path.with_name(path.name + '.tmp.npz')
    np.savez(tmp, **shard)
    os.replace(tmp, path)
    return shard


def generate(cfg: MsnnDatasetConfig, out_dir, workers: int = 1, progress: bool = True,
             decide_all=None) -> dict:
    """Label traces until every AP type has ``cfg.per_type`` samples; write the dataset.

    Args:
        cfg: the dataset configuration (validated here).
        out_dir: output folder (created).
        workers: parallel processes (1 = in this process).
        progress: show a progress bar on stderr.
        decide_all: a host decider replacing ATCNN (tests); see :class:`TraceContext`.

    Returns:
        The metadata written to ``meta.json``.
    """
    cfg.validate()
    out_dir = Path(out_dir)
    key = cfg.key()
    shard_dir = out_dir / 'shards' / key
    shard_dir.mkdir(parents=True, exist_ok=True)
    for stale in (out_dir / 'shards').iterdir():
        if stale.is_dir() and stale.name != key:
            shutil.rmtree(stale)  # labelled with another ATCNN or setting
    key_ctx = (cfg.scenario, cfg.atcnn_path)
    saved = _CONTEXT.pop(key_ctx, None)
    # Build the channel map and load ATCNN once, before forking.
    _CONTEXT[key_ctx] = TraceContext(cfg, decide_all) if decide_all else saved or \
        TraceContext(cfg)
    try:
        shards, counts = _collect(cfg, shard_dir, workers, progress)
    finally:
        if decide_all is not None:  # an injected decider must not outlive this call
            _CONTEXT.pop(key_ctx)
    if not (counts[1:] >= cfg.per_type).all():
        raise ConfigError(f'{cfg.max_traces} traces gave only {counts[1:].tolist()} samples '
                          f'of types I..IV; lower --per-type')
    data = _select(shards, cfg.per_type)
    meta = _meta(cfg, key, data, len(shards))
    save_labels(out_dir, data, meta)
    return meta


def _collect(cfg, shard_dir, workers, progress) -> tuple:
    """Shards in index order until every type has ``per_type`` samples (or max_traces)."""
    from tqdm import tqdm
    counts = np.zeros(5, dtype=np.int64)
    shards = []
    bar = tqdm(total=4 * cfg.per_type, desc=f'msnn labels ({cfg.criterion})', unit='sample',
               disable=not progress, file=sys.stderr)
    with fork_pool(workers) as pool:
        jobs = ((cfg, k, str(shard_dir)) for k in range(cfg.max_traces))
        for shard in pool.imap(_shard_worker, jobs):
            shards.append(shard)
            before = np.minimum(counts[1:], cfg.per_type).sum()
            counts += np.bincount(shard['ap_type'], minlength=5)
            bar.update(int(np.minimum(counts[1:], cfg.per_type).sum() - before))
            bar.set_postfix(traces=len(shards), I=counts[1], II=counts[2], III=counts[3],
                            IV=counts[4])
            if (counts[1:] >= cfg.per_type).all():
                break
    bar.close()
    return shards, counts


class InProcessPool:
    """Pool stand-in for ``workers = 1`` (no fork, same order)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    @staticmethod
    def imap(fn, items):
        return map(fn, items)


def fork_pool(workers: int):
    """A fork pool of ``workers`` processes, or :class:`InProcessPool` for one."""
    if workers <= 1:
        return InProcessPool()
    # fork: workers inherit the built channel and ATCNN (_CONTEXT).
    return multiprocessing.get_context('fork').Pool(workers)


def _select(shards, per_type: int) -> dict:
    """The first ``per_type`` rows of each AP type, in trace/t0/UE order."""
    data = {name: np.concatenate([s[name] for s in shards]) for name in COLUMNS}
    keep = np.zeros(len(data['ap_type']), dtype=bool)
    for ap_type in range(1, 5):
        keep[np.flatnonzero(data['ap_type'] == ap_type)[:per_type]] = True
    return {name: values[keep] for name, values in data.items()}


def _meta(cfg, key, data, n_traces) -> dict:
    stats = {}
    for ap_type in range(1, 5):
        labels = data['label_s'][data['ap_type'] == ap_type]
        stats[str(ap_type)] = {'n': int(len(labels)), 'mean_label_s': float(labels.mean()),
                               'at_cap_fraction': float(np.mean(labels >= 2.0 - 1e-9)),
                               'at_min_fraction': float(np.mean(labels <= 0.01 + 1e-9))}
    settings = dataclasses.asdict(cfg)
    settings.pop('scenario')
    settings['speed_range'] = list(cfg.speed_range)
    return {'kind': 'msnn-labels', 'criterion': cfg.criterion, 'seed': cfg.seed,
            'per_type': cfg.per_type, 'settings': settings, 'shard_key': key,
            'traces_used': n_traces, 'scenario_name': cfg.scenario.name,
            'scenario_hash': cfg.scenario.physics_hash(),
            'atcnn_model': str(cfg.resolved_atcnn_path()),
            'atcnn_sha256': file_digest(cfg.resolved_atcnn_path()), 'label_stats': stats,
            'command': cli_command()}


def cli_command() -> str:
    """The ``hlwnet ...`` command line of this process (for metadata and model cards)."""
    return ' '.join(['hlwnet'] + sys.argv[1:])


def save_labels(out_dir, data: dict, meta: dict) -> None:
    """Write ``msnn_labels.npz`` and ``meta.json`` into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    np.savez(out_dir / LABELS_FILE, **data)
    (out_dir / META_FILE).write_text(json.dumps(meta, indent=2, sort_keys=True) + '\n')


def load_labels(data_dir) -> tuple:
    """Read a dataset folder: ``(columns dict, meta dict)``.

    Raises:
        ConfigError: the folder or its files are missing or unreadable (``--data``).
    """
    data_dir = Path(data_dir)
    try:
        meta = json.loads((data_dir / META_FILE).read_text())
        with np.load(data_dir / LABELS_FILE, allow_pickle=False) as npz:
            data = {name: npz[name] for name in COLUMNS}
    except (OSError, ValueError, KeyError) as exc:
        raise ConfigError(f'--data {data_dir}: not an MSNN label dataset (need {LABELS_FILE} '
                          f'and {META_FILE} from `hlwnet dataset msnn`): {exc}') from None
    if meta.get('kind') != 'msnn-labels':
        raise ConfigError(f'--data {data_dir}: {META_FILE} is not an MSNN label dataset')
    return data, meta


# --- CLI ---------------------------------------------------------------------------------
def add_dataset_arguments(parser) -> None:
    """Flags of ``hlwnet dataset msnn``."""
    parser.add_argument('--per-type', type=int, default=2000, metavar='N',
                        help='samples per AP type I..IV (default 2000)')
    parser.add_argument('--criterion', choices=msnn_labels.CRITERIA, default='paper',
                        help="label criterion: 'paper' = interval averages against the ideal "
                             "ATCNN re-run every 10 ms, only the target held (default); "
                             "'ji2024' = the authors' instantaneous check, every UE held")
    parser.add_argument('--seed', type=int, default=0, help='base seed (default 0)')
    parser.add_argument('--out', required=True, metavar='DIR', help='output folder')
    parser.add_argument('--scenario', default='ji2024', metavar='NAME|FILE',
                        help='scenario preset or YAML file (default ji2024)')
    parser.add_argument('--set', action='append', default=[], metavar='FIELD=VALUE',
                        help='override a scenario field (repeatable)')
    parser.add_argument('--ues', type=int, default=50, help='UEs per trace (default 50)')
    parser.add_argument('--speed-min', type=float, default=0.0,
                        help='per-leg speeds U(min, max] m/s (default 0)')
    parser.add_argument('--speed-max', type=float, default=10.0, help='(default 10 m/s)')
    parser.add_argument('--trace-s', type=float, default=10.0,
                        help='span of reference instants per trace, s (default 10)')
    parser.add_argument('--t0-spacing', type=float, default=1.0, metavar='S',
                        help='seconds between reference instants t0 (default 1)')
    parser.add_argument('--degradation', type=float, default=msnn_labels.DEGRADATION,
                        metavar='FRACTION',
                        help='allowed throughput drop dG, in (0, 1) (default 0.05 = 5 %%)')
    parser.add_argument('--rule', choices=('max', 'first'), default='max',
                        help="paper criterion: the largest T meeting the 5 %% bound "
                             "('max', the paper's max{T}) or the T before the first miss")
    parser.add_argument('--target-rate', type=float, metavar='MBPS',
                        help="ji2024 criterion: the labelled UE's rate requirement (the "
                             "authors' final set: 50); default: drawn like the others")
    parser.add_argument('--atcnn-model', metavar='FILE',
                        help='ATCNN model file (default: the shipped one of the scenario)')
    parser.add_argument('--workers', type=int, default=min(2, os.cpu_count() or 1),
                        help='parallel processes (default: min(2, CPUs))')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def run_dataset(args) -> int:
    """Handler of ``hlwnet dataset msnn``; prints the per-type summary."""
    from hlwnet_ros.scenario import load_scenario
    scenario = load_scenario(args.scenario, args.set)
    cfg = MsnnDatasetConfig(
        scenario=scenario, criterion=args.criterion, per_type=args.per_type, seed=args.seed,
        n_ues=args.ues, speed_range=(args.speed_min, args.speed_max), trace_s=args.trace_s,
        t0_spacing_s=args.t0_spacing, degradation=args.degradation, paper_rule=args.rule,
        atcnn_path=args.atcnn_model, target_rate_mbps=args.target_rate)
    if args.workers < 1:
        raise ConfigError(f'--workers = {args.workers} must be >= 1')
    meta = generate(cfg, args.out, workers=args.workers, progress=not args.no_progress)
    print(f'wrote {Path(args.out) / LABELS_FILE} ({meta["traces_used"]} traces, '
          f'criterion {cfg.criterion})')
    for ap_type, st in meta['label_stats'].items():
        print(f'  type {ap_type}: n={st["n"]} mean label {st["mean_label_s"]:.3f} s, '
              f'{100 * st["at_cap_fraction"]:.1f} % at 2 s')
    return 0
