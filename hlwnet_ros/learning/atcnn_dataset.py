"""The GT-labelled ATCNN dataset: random static snapshots, sharded, resumable, parallel.

A snapshot draws ``N_u`` uniformly from ``ues_min..ues_max``, UE positions uniformly in the
room and data rates from the traffic model, looks up the clipped SINR of every UE to every
AP, and labels every UE with its host AP from game theory with ``N_f`` = all APs (the
authors' ATCNN label generation, MODEL.md §6.5, §7.1). Every UE of a snapshot is one target
sample. Snapshots are stored unmirrored; the mirror mapping (:mod:`mirror`) is applied when
batches are drawn.

Layout of ``DIR``: ``dataset.json`` (the settings) and ``shard_NNNNN.npz`` files of
``shard_size`` snapshots each. Shard ``k`` is generated from
``np.random.SeedSequence([seed, k])`` alone, so shards are independent, can run in parallel
and an interrupted run resumes by generating only the missing shards.
"""

import dataclasses
import json
import math
import multiprocessing
import os
import zipfile
from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ConfigError, HlwnetError

#: Bump when the shard contents change.
DATASET_VERSION = 1
SETTINGS_FILE = 'dataset.json'


@dataclasses.dataclass
class Snapshots:
    """Concatenated unmirrored snapshots.

    The rows of snapshot ``s`` are ``offsets[s] : offsets[s] + n_ues[s]``.
    """

    sinr_db: np.ndarray
    """(rows, A) clipped SINR, dB, float32."""
    rates_mbps: np.ndarray
    """(rows,) data-rate requirements, Mbps, float32."""
    labels: np.ndarray
    """(rows,) GT host AP of every UE, int."""
    n_ues: np.ndarray
    """(S,) UEs per snapshot."""
    offsets: np.ndarray
    """(S,) first row of each snapshot."""
    meta: dict = dataclasses.field(default_factory=dict)
    """The dataset settings (``dataset.json``)."""

    @property
    def n_samples(self) -> int:
        """Target samples (= rows)."""
        return int(self.n_ues.sum())


def concat(snapshot_list, meta=None) -> Snapshots:
    """Build :class:`Snapshots` from a list of ``(sinr_db, rates_mbps, labels)`` tuples."""
    n = np.array([len(s[0]) for s in snapshot_list], dtype=np.int64)
    return Snapshots(
        sinr_db=np.concatenate([s[0] for s in snapshot_list]).astype(np.float32),
        rates_mbps=np.concatenate([s[1] for s in snapshot_list]).astype(np.float32),
        labels=np.concatenate([s[2] for s in snapshot_list]).astype(np.int16),
        n_ues=n, offsets=np.cumsum(n) - n, meta=dict(meta or {}))


def draw_snapshot(sc, channel, ues_range, rng) -> tuple:
    """One random static snapshot: ``(positions (N,2), sinr_db (N,A), rates_mbps (N,))``."""
    from hlwnet_ros.traffic import draw_rates

    n = int(rng.integers(ues_range[0], ues_range[1] + 1))
    xy = rng.uniform((0.0, 0.0), (sc.room_length_m, sc.room_width_m), size=(n, 2))
    rates = draw_rates(sc, n, rng)
    return xy, np.asarray(channel.sinr_db(xy)), np.asarray(rates, dtype=float)


def gt_labels(sc, sinr_db, rates_mbps, rng) -> np.ndarray:
    """GT host APs with ``N_f`` = all APs (the authors' label generation)."""
    from hlwnet_ros.physics.capacity import capacity_mbps
    from hlwnet_ros.policies.game_theory import solve_gt

    return np.asarray(solve_gt(capacity_mbps(sinr_db, sc), sinr_db, rates_mbps, rng,
                               n_candidates=sc.n_aps,
                               target_satisfaction=sc.gt_target_satisfaction,
                               max_rounds=sc.gt_max_rounds))


def shard_rngs(seed: int, shard: int) -> tuple:
    """``(scene_rng, gt_rng)`` of shard ``shard``: independent of every other shard."""
    scene, gt = np.random.SeedSequence([seed, shard]).spawn(2)
    return np.random.default_rng(scene), np.random.default_rng(gt)


def generate_shard(sc, seed: int, shard: int, count: int, ues_range, channel=None) -> dict:
    """Arrays of ``count`` snapshots of shard ``shard`` (deterministic in its arguments)."""
    from hlwnet_ros.physics.channel import make_channel

    channel = channel or make_channel(sc)
    scene_rng, gt_rng = shard_rngs(seed, shard)
    parts = []
    for _ in range(count):
        _, sinr, rates = draw_snapshot(sc, channel, ues_range, scene_rng)
        parts.append((sinr, rates, gt_labels(sc, sinr, rates, gt_rng)))
    snaps = concat(parts)
    return {'sinr_db': snaps.sinr_db, 'rates_mbps': snaps.rates_mbps,
            'labels': snaps.labels, 'n_ues': snaps.n_ues.astype(np.int16)}


def shard_path(out_dir, shard: int) -> Path:
    """File of shard ``shard``."""
    return Path(out_dir) / f'shard_{shard:05d}.npz'


def shard_counts(snapshots: int, shard_size: int) -> list:
    """Snapshots in each shard (the last one may be short)."""
    n_shards = math.ceil(snapshots / shard_size)
    return [min(shard_size, snapshots - k * shard_size) for k in range(n_shards)]


def _read_shard(path: Path):
    """Arrays of a shard, or ``None`` if it is missing or unreadable (then it is redone)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in ('sinr_db', 'rates_mbps', 'labels', 'n_ues')}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def _write_shard(path: Path, arrays: dict) -> None:
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'wb') as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)


def _worker(job):
    sc, seed, shard, count, ues_range, out_dir = job
    _write_shard(shard_path(out_dir, shard),
                 generate_shard(sc, seed, shard, count, ues_range, channel=_worker_channel(sc)))
    return count


_CHANNELS: dict = {}


def _worker_channel(sc):
    """One channel per worker process (the SINR map is built or loaded once)."""
    from hlwnet_ros.physics.channel import make_channel

    key = sc.physics_hash()
    if key not in _CHANNELS:
        _CHANNELS[key] = make_channel(sc)
    return _CHANNELS[key]


def settings(sc, seed: int, snapshots: int, shard_size: int, ues_range) -> dict:
    """The ``dataset.json`` contents of a dataset."""
    return {'kind': 'atcnn-dataset', 'version': DATASET_VERSION, 'seed': seed,
            'snapshots': snapshots, 'shard_size': shard_size, 'ues_min': ues_range[0],
            'ues_max': ues_range[1], 'scenario_name': sc.name,
            'scenario_hash': sc.physics_hash(), 'scenario': sc.to_dict(),
            'gt_candidates': sc.n_aps}


def check_ues_range(ues_range) -> None:
    """Raise :class:`ConfigError` unless ``2 <= ues_min <= ues_max <= 100``."""
    lo, hi = ues_range
    if not 2 <= lo <= hi <= 100:
        raise ConfigError(f'--ues-min/--ues-max = {lo}/{hi} out of range: need '
                          f'2 <= ues-min <= ues-max <= 100 (the mirror mapping)')


def build_dataset(sc, out_dir, *, snapshots: int, seed: int, shard_size: int = 50,
                  ues_range=(10, 100), workers: int = None, progress: bool = True) -> dict:
    """Generate (or resume) a dataset in ``out_dir``; returns its settings.

    Raises:
        ConfigError: bad counts, or ``out_dir`` holds a dataset with other settings.
    """
    if snapshots < 1:
        raise ConfigError(f'--snapshots must be >= 1, got {snapshots}')
    if shard_size < 1:
        raise ConfigError(f'--shard-size must be >= 1, got {shard_size}')
    check_ues_range(ues_range)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    wanted = settings(sc, seed, snapshots, shard_size, ues_range)
    _check_existing(out_dir, wanted)
    counts = shard_counts(snapshots, shard_size)
    todo = [(sc, seed, k, c, tuple(ues_range), str(out_dir)) for k, c in enumerate(counts)
            if not _shard_ok(shard_path(out_dir, k), c)]
    with open(out_dir / SETTINGS_FILE, 'w', encoding='utf-8') as fh:
        json.dump({**wanted, 'complete': False}, fh, indent=2)
    _run_jobs(todo, workers or os.cpu_count() or 1, snapshots, snapshots - sum(j[3] for j in todo),
              progress)
    with open(out_dir / SETTINGS_FILE, 'w', encoding='utf-8') as fh:
        json.dump({**wanted, 'complete': True}, fh, indent=2)
    return wanted


def _shard_ok(path: Path, count: int) -> bool:
    arrays = _read_shard(path) if path.is_file() else None
    return arrays is not None and len(arrays['n_ues']) == count


def _check_existing(out_dir: Path, wanted: dict) -> None:
    path = out_dir / SETTINGS_FILE
    if not path.is_file():
        return
    try:
        old = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return
    keys = ('version', 'seed', 'shard_size', 'ues_min', 'ues_max', 'scenario_hash')
    diff = [k for k in keys if old.get(k) != wanted[k]]
    if diff:
        raise ConfigError(f'{out_dir} holds a dataset with other settings ({", ".join(diff)}); '
                          f'use another --out or delete it')


def _run_jobs(todo, workers, total, done, progress) -> None:
    from tqdm import tqdm

    bar = tqdm(total=total, initial=done, unit='snapshot', desc='atcnn dataset',
               disable=not progress)
    if workers <= 1 or len(todo) <= 1:
        for job in todo:
            bar.update(_worker(job))
    else:
        with multiprocessing.get_context('fork').Pool(min(workers, len(todo))) as pool:
            for count in pool.imap_unordered(_worker, todo):
                bar.update(count)
    bar.close()


def load_dataset(out_dir, limit: int = None) -> Snapshots:
    """Load a complete dataset (optionally its first ``limit`` snapshots).

    Raises:
        HlwnetError: missing or incomplete dataset (the message says how to resume).
    """
    out_dir = Path(out_dir)
    path = out_dir / SETTINGS_FILE
    if not path.is_file():
        raise ConfigError(f'--data {out_dir}: no {SETTINGS_FILE} found; create it with '
                          f'`hlwnet dataset atcnn --out {out_dir}`')
    meta = json.loads(path.read_text(encoding='utf-8'))
    parts, missing = [], []
    for k, count in enumerate(shard_counts(meta['snapshots'], meta['shard_size'])):
        arrays = _read_shard(shard_path(out_dir, k))
        if arrays is None or len(arrays['n_ues']) != count:
            missing.append(k)
            continue
        parts.append(arrays)
    if missing:
        raise HlwnetError(f'dataset {out_dir} is incomplete ({len(missing)} shards missing); '
                          f'rerun `hlwnet dataset atcnn` with the same flags to resume')
    snaps = Snapshots(
        sinr_db=np.concatenate([p['sinr_db'] for p in parts]),
        rates_mbps=np.concatenate([p['rates_mbps'] for p in parts]),
        labels=np.concatenate([p['labels'] for p in parts]),
        n_ues=np.concatenate([p['n_ues'] for p in parts]).astype(np.int64),
        offsets=np.zeros(0, np.int64), meta=meta)
    snaps.offsets = np.cumsum(snaps.n_ues) - snaps.n_ues
    return subset(snaps, limit) if limit else snaps


def subset(snaps: Snapshots, count: int) -> Snapshots:
    """The first ``count`` snapshots of ``snaps``."""
    count = min(count, len(snaps.n_ues))
    rows = int(snaps.offsets[count - 1] + snaps.n_ues[count - 1])
    return Snapshots(snaps.sinr_db[:rows], snaps.rates_mbps[:rows], snaps.labels[:rows],
                     snaps.n_ues[:count], snaps.offsets[:count], dict(snaps.meta))
