"""ATCNN in torch, for training only (MODEL.md §6.4-6.5); inference runs in numpy.

The network (16 LiFi APs, M = 100 slots):

* condition: Linear(1800, 512) BN ReLU, Linear(512, 128) BN ReLU, Linear(128, 18) BN ReLU,
  over all M slots (the target in slot 0 included, as the authors did);
* target: Linear(18, 18, bias=False) over slot 0;
* combiner: Linear(36, 17, bias=False) over ``[target, condition]``, then softmax.

Training minimises the cross-entropy of the softmax output against the GT host of the target
UE. Unlike the authors' code we feed the logits (not the softmax output) to
``CrossEntropyLoss``, which avoids their double softmax; the exported network is unchanged.
"""

import contextlib
import dataclasses
import time

import numpy as np
import torch
from torch import nn

from hlwnet_ros.learning.mirror import N_SLOTS, normalise_snr, shuffle_conditions, slot_tables

#: Hidden widths of the condition branch for 16 LiFi APs (the authors' ATCNN_16LiFi_100UE).
HIDDEN = (512, 128)


class AtcnnNet(nn.Module):
    """The target-condition network; ``forward`` returns logits, :meth:`probabilities` softmax."""

    def __init__(self, n_aps: int = 17, n_slots: int = N_SLOTS, hidden=HIDDEN):
        super().__init__()
        user_dim = n_aps + 1
        widths = (n_slots * user_dim, *hidden, user_dim)
        layers = []
        for w_in, w_out in zip(widths, widths[1:]):
            layers += [nn.Linear(w_in, w_out), nn.BatchNorm1d(w_out), nn.ReLU()]
        self.condition = nn.Sequential(*layers)
        self.target = nn.Linear(user_dim, user_dim, bias=False)
        self.combiner = nn.Linear(2 * user_dim, n_aps, bias=False)
        self.n_aps, self.n_slots = n_aps, n_slots

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits (B, A) of mirrored normalised inputs ``x`` (B, M, A + 1)."""
        cond = self.condition(x.flatten(1))
        return self.combiner(torch.cat([self.target(x[:, 0]), cond], dim=1))

    def probabilities(self, x: torch.Tensor) -> torch.Tensor:
        """Softmax output (B, A): the ATCNN's y."""
        return torch.softmax(self.forward(x), dim=1)


def export_arrays(net: AtcnnNet) -> dict:
    """Numpy float32 arrays of ``net`` under the names :mod:`atcnn_inference` reads."""
    out = {}
    for k, idx in enumerate(range(0, len(net.condition), 3)):
        lin, bn = net.condition[idx], net.condition[idx + 1]
        out[f'cond{k}_weight'] = lin.weight
        out[f'cond{k}_bias'] = lin.bias
        out[f'bn{k}_weight'] = bn.weight
        out[f'bn{k}_bias'] = bn.bias
        out[f'bn{k}_mean'] = bn.running_mean
        out[f'bn{k}_var'] = bn.running_var
    out['target_weight'] = net.target.weight
    out['combiner_weight'] = net.combiner.weight
    arrays = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in out.items()}
    arrays['bn_eps'] = np.float32(net.condition[1].eps)
    return arrays


@dataclasses.dataclass
class TrainConfig:
    """Hyper-parameters of :func:`train` (the authors' values by default)."""

    epochs: int = 50
    """Maximum number of epochs (the authors ran 51)."""
    batch_size: int = 256
    """Samples per Adam step."""
    lr: float = 5e-4
    """Adam learning rate."""
    weight_decay: float = 1e-3
    """Adam (L2) weight decay."""
    val_fraction: float = 0.1
    """Fraction of the snapshots held out for validation (split by snapshot)."""
    patience: int = 4
    """Stop after this many epochs without a higher validation accuracy."""
    shuffle_conditions: bool = True
    """Augment: draw the condition UEs of every training sample in a random order."""
    seed: int = 0
    """Seed of the split, the initialisation and the batch order."""
    threads: int = 2
    """torch CPU threads."""


class SampleSet:
    """Every (snapshot, target) pair of some snapshots, with batched mirroring."""

    def __init__(self, snaps, snapshot_ids: np.ndarray):
        n = snaps.n_ues[snapshot_ids]
        self.offsets = np.repeat(snaps.offsets[snapshot_ids], n)
        self.n_ues = np.repeat(n, n)
        starts = np.repeat(np.cumsum(n) - n, n)
        self.targets = np.arange(n.sum()) - starts
        self.labels = torch.from_numpy(snaps.labels[self.offsets + self.targets].astype(np.int64))
        self.snr_n = normalise_snr(snaps.sinr_db)
        self.rates = snaps.rates_mbps.astype(np.float32)
        self.tables = slot_tables(N_SLOTS)

    def __len__(self):
        return len(self.targets)

    def batch(self, idx: np.ndarray, shuffle_rng=None):
        """``(inputs (B, M, A+1), labels (B,))`` tensors of samples ``idx``.

        With ``shuffle_rng`` the condition UEs of each sample come in a random order
        (:func:`~hlwnet_ros.learning.mirror.shuffle_conditions`), else in index order.
        """
        rows, div = self.tables.gather_index(self.offsets[idx], self.n_ues[idx],
                                             self.targets[idx])
        if shuffle_rng is not None:
            rows = shuffle_conditions(rows, self.n_ues[idx], shuffle_rng)
        x = self.tables.features(self.snr_n, self.rates, rows, div)
        return torch.from_numpy(x), self.labels[idx]


def split_snapshots(n_snapshots: int, val_fraction: float, seed: int):
    """Seeded split of snapshot indices into ``(train, validation)`` arrays."""
    order = np.random.default_rng(seed).permutation(n_snapshots)
    n_val = max(1, int(round(val_fraction * n_snapshots))) if val_fraction > 0 else 0
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def evaluate(net: AtcnnNet, samples: SampleSet, batch_size: int = 2048) -> tuple:
    """Mean cross-entropy and accuracy of ``net`` (eval mode) on ``samples``."""
    net.eval()
    loss_sum, hits = 0.0, 0
    with torch.no_grad():
        for start in range(0, len(samples), batch_size):
            x, y = samples.batch(np.arange(start, min(start + batch_size, len(samples))))
            logits = net(x)
            loss_sum += float(nn.functional.cross_entropy(logits, y, reduction='sum'))
            hits += int((logits.argmax(1) == y).sum())
    return loss_sum / len(samples), hits / len(samples)


@contextlib.contextmanager
def flushed_denormals():
    """Flush subnormals to zero inside the block, then restore IEEE behaviour.

    Weight decay breeds subnormal weights, which are very slow; the flag is process-global
    CPU state (FTZ/DAZ), so leaving it set would change float semantics for everything after.
    """
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


def train(snaps, cfg: TrainConfig, log=None, progress: bool = True, on_best=None) -> dict:
    """Train an ATCNN on GT-labelled snapshots.

    Args:
        snaps: :class:`~hlwnet_ros.learning.atcnn_dataset.Snapshots`.
        cfg: hyper-parameters.
        log: optional callable receiving each epoch's row (dict).
        progress: show a tqdm bar per epoch.
        on_best: optional callable ``(partial_result)`` after every epoch that raises the
            validation accuracy (checkpointing: an interrupted run keeps its best model).

    Returns:
        ``{'arrays', 'history', 'best_epoch', 'train_samples', 'val_samples', 'metrics'}``;
        ``arrays`` are the exported weights of the epoch with the best validation accuracy.
    """
    torch.set_num_threads(cfg.threads)
    with flushed_denormals():
        return _train(snaps, cfg, log, progress, on_best)


def _train(snaps, cfg, log, progress, on_best) -> dict:
    from tqdm import tqdm

    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    train_ids, val_ids = split_snapshots(len(snaps.n_ues), cfg.val_fraction, cfg.seed)
    train_set = SampleSet(snaps, train_ids)
    val_set = SampleSet(snaps, val_ids) if len(val_ids) else train_set
    net = AtcnnNet(snaps.sinr_db.shape[1])
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    history, best, best_arrays, stale = [], None, export_arrays(net), 0
    for epoch in range(1, cfg.epochs + 1):
        t0 = time.perf_counter()
        train_loss, train_acc = _train_epoch(net, opt, train_set, cfg, rng,
                                             tqdm if progress else None, epoch)
        val_loss, val_acc = evaluate(net, val_set)
        row = {'epoch': epoch, 'train_loss': train_loss, 'train_accuracy': train_acc,
               'val_loss': val_loss, 'val_accuracy': val_acc,
               'seconds': round(time.perf_counter() - t0, 2)}
        history.append(row)
        if log:
            log(row)
        if best is None or val_acc > best['val_accuracy']:
            best, best_arrays, stale = row, export_arrays(net), 0
            if on_best:
                on_best(_result(best, best_arrays, history, train_set, val_set))
        else:
            stale += 1
            if stale >= cfg.patience:
                break
    return _result(best, best_arrays, history, train_set, val_set)


def _result(best, arrays, history, train_set, val_set) -> dict:
    return {'arrays': arrays, 'history': list(history), 'best_epoch': best['epoch'],
            'train_samples': len(train_set), 'val_samples': len(val_set),
            'metrics': {k: best[k] for k in ('train_loss', 'train_accuracy', 'val_loss',
                                             'val_accuracy')}}


def _train_epoch(net, opt, samples, cfg, rng, bar, epoch) -> tuple:
    net.train()
    batch_size = cfg.batch_size
    shuffle_rng = rng if cfg.shuffle_conditions else None
    order = rng.permutation(len(samples))
    # A last batch of one sample would break BatchNorm; fold it into the previous batch.
    starts = list(range(0, len(order), batch_size))
    if len(starts) > 1 and len(order) - starts[-1] < 2:
        starts.pop()
    bounds = list(zip(starts, starts[1:] + [len(order)]))
    loss_sum, hits, seen = 0.0, 0, 0
    it = bar(bounds, desc=f'epoch {epoch}', leave=False, unit='batch') if bar else bounds
    for lo, hi in it:
        x, y = samples.batch(order[lo:hi], shuffle_rng)
        logits = net(x)
        loss = nn.functional.cross_entropy(logits, y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        loss_sum += float(loss.detach()) * len(y)
        hits += int((logits.detach().argmax(1) == y).sum())
        seen += len(y)
    return loss_sum / seen, hits / seen


def torch_probabilities(arrays: dict, x: np.ndarray) -> np.ndarray:
    """Eval-mode softmax of a network rebuilt from exported ``arrays`` (parity checks, bench)."""
    net = net_from_arrays(arrays)
    with torch.no_grad():
        return net.probabilities(torch.from_numpy(np.asarray(x, np.float32))).numpy()


def net_from_arrays(arrays: dict) -> AtcnnNet:
    """Rebuild an eval-mode :class:`AtcnnNet` from :func:`export_arrays` output."""
    n_aps = arrays['combiner_weight'].shape[0]
    n_slots = arrays['cond0_weight'].shape[1] // (n_aps + 1)
    hidden = tuple(arrays[f'cond{k}_weight'].shape[0] for k in range(len(HIDDEN)))
    net = AtcnnNet(n_aps, n_slots, hidden)
    for k, idx in enumerate(range(0, len(net.condition), 3)):
        lin, bn = net.condition[idx], net.condition[idx + 1]
        lin.weight.data = torch.from_numpy(arrays[f'cond{k}_weight'].copy())
        lin.bias.data = torch.from_numpy(arrays[f'cond{k}_bias'].copy())
        bn.weight.data = torch.from_numpy(arrays[f'bn{k}_weight'].copy())
        bn.bias.data = torch.from_numpy(arrays[f'bn{k}_bias'].copy())
        bn.running_mean.data = torch.from_numpy(arrays[f'bn{k}_mean'].copy())
        bn.running_var.data = torch.from_numpy(arrays[f'bn{k}_var'].copy())
        bn.eps = float(arrays['bn_eps'])
    net.target.weight.data = torch.from_numpy(arrays['target_weight'].copy())
    net.combiner.weight.data = torch.from_numpy(arrays['combiner_weight'].copy())
    return net.eval()


def torch_decision_fns(arrays: dict, sinr_db, rates_mbps, target: int = 0) -> dict:
    """Zero-argument callables timing the torch twin of each numpy inference path.

    ``'single'`` mirrors one target and runs the network on it; ``'batched'`` mirrors every
    UE and runs one batch (the authors' way: dense input, eval mode, no grad).
    """
    from hlwnet_ros.learning.mirror import mirror_all, mirror_input

    net = net_from_arrays(arrays)

    def single():  # denormals flushed as the numpy path flushes subnormal weights
        x = torch.from_numpy(mirror_input(sinr_db, rates_mbps, target)[None])
        with torch.no_grad(), flushed_denormals():
            return int(net(x).argmax(1))

    def batched():
        x = torch.from_numpy(mirror_all(sinr_db, rates_mbps))
        with torch.no_grad(), flushed_denormals():
            return net(x).argmax(1).numpy()

    return {'single': single, 'batched': batched}


def set_threads(n: int) -> int:
    """Set torch's intra-op threads; returns the previous count."""
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    return old
