"""ATCNN weights and a plain-numpy forward for one target UE (no numba, no torch).

:class:`AtcnnWeights` loads a model file with its checks, folds BatchNorm into the linear
layers (float64 arithmetic, then float32) and sums the first layer's slot weights per
condition position for a given UE count (see :mod:`atcnn_inference` for the algebra).
:class:`NumpyAtcnn` adds a numpy forward of one target: what the UE agent runs, since
importing numba would add about 120 MB to every agent process (80 MB budget), and what the
engine's ``ms-atcnn`` runs, since a process's first numba call costs about 0.5 s.
:class:`~hlwnet_ros.learning.atcnn_inference.AtcnnModel` builds on the same weights and
runs its first layer in numba kernels; both decide the same host.
"""

import collections

import numpy as np

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning import model_files
from hlwnet_ros.learning.mirror import (RATE_MAX_MBPS, SNR_MAX_DB, SNR_MIN_DB, check_ues,
                                        rate_divisors)

KIND = 'atcnn'
#: Condition layers of the network (Linear + BN + ReLU each).
N_COND_LAYERS = 3
#: Per-UE-count folded first-layer matrices kept.
SLOT_CACHE_SIZE = 8
#: Output rows folded at a time (bounds the float64 temporaries, so agents stay small).
FOLD_ROWS = 64
_SNR_MIN = np.float32(SNR_MIN_DB)
_SNR_SPAN = np.float32(SNR_MAX_DB - SNR_MIN_DB)
_RATE_SCALE = np.float32(np.log10(RATE_MAX_MBPS))
_ARRAY_NAMES = [f'{p}{k}_{s}' for k in range(N_COND_LAYERS)
                for p, s in [('cond', 'weight'), ('cond', 'bias'), ('bn', 'weight'),
                             ('bn', 'bias'), ('bn', 'mean'), ('bn', 'var')]]


def flush_subnormals(w: np.ndarray) -> np.ndarray:
    """Zero the float32 subnormals of ``w`` in place and return it.

    Weight decay leaves many weights below 1.2e-38; each costs the CPU a microcode assist
    (a 25x slower first layer), and their contribution is far below float32 resolution.
    """
    w[np.abs(w) < np.finfo(np.float32).tiny] = 0.0
    return w


def fold_batchnorm(arrays: dict) -> list:
    """``[(W (in, out), b (out,)), ...]`` of the condition layers with BatchNorm folded in."""
    eps = float(arrays['bn_eps'])
    layers = []
    for k in range(N_COND_LAYERS):
        w = arrays[f'cond{k}_weight']
        scale = arrays[f'bn{k}_weight'] / np.sqrt(arrays[f'bn{k}_var'].astype(np.float64) + eps)
        bias = (arrays[f'cond{k}_bias'] - arrays[f'bn{k}_mean']) * scale + arrays[f'bn{k}_bias']
        folded = np.empty((w.shape[1], w.shape[0]), np.float32)
        for lo in range(0, w.shape[0], FOLD_ROWS):
            rows = slice(lo, lo + FOLD_ROWS)
            folded[:, rows] = (w[rows].astype(np.float64) * scale[rows, None]).T
        layers.append((flush_subnormals(folded), flush_subnormals(bias.astype(np.float32))))
    return layers


class AtcnnWeights:
    """A trained ATCNN's folded weights, shared by the numpy and the numba forward."""

    def __init__(self, arrays: dict, meta=None, path=None):
        self.meta, self.path = meta or {}, path
        self.n_aps = arrays['combiner_weight'].shape[0]
        self.user_dim = self.n_aps + 1
        self.n_slots = arrays['cond0_weight'].shape[1] // self.user_dim
        self.layers = fold_batchnorm(arrays)
        self.w_slots = self.layers[0][0].reshape(self.n_slots, self.user_dim, -1)
        self.w_target = flush_subnormals(np.ascontiguousarray(arrays['target_weight'].T,
                                                              dtype=np.float32))
        comb = flush_subnormals(arrays['combiner_weight'].T.astype(np.float32))
        self.comb_target = np.ascontiguousarray(comb[:self.user_dim])
        self.comb_cond = np.ascontiguousarray(comb[self.user_dim:])
        self._slot_cache = collections.OrderedDict()

    @classmethod
    def load(cls, path=None, scenario=None):
        """Load a model file; ``path=None`` picks the shipped model of the scenario's preset.

        Raises:
            ModelFileError: missing, corrupt or incomplete file, or a scenario-hash mismatch
                (naming the file and both hashes).
        """
        if path is None:
            path = model_files.shipped_model_path(KIND, scenario.name if scenario else 'ji2024')
        arrays, meta = model_files.load_model(path, KIND, scenario)
        model_files.require_arrays(arrays, _ARRAY_NAMES + ['bn_eps', 'target_weight',
                                                           'combiner_weight'], path)
        try:
            return cls(arrays, meta, path)
        except (ValueError, IndexError) as exc:
            raise ModelFileError(f'model file {path} has inconsistent array shapes: '
                                 f'{exc}') from None

    def check_snapshot(self, sinr_db, target=None) -> np.ndarray:
        """``sinr_db`` as an (N, A) array; raises on a wrong shape, UE count or target."""
        sinr_db = np.asarray(sinr_db)
        if sinr_db.ndim != 2 or sinr_db.shape[1] != self.n_aps:
            raise ValueError(f'sinr_db must be (N, {self.n_aps}), got {sinr_db.shape}')
        if target is not None and not 0 <= target < len(sinr_db):
            raise IndexError(f'target {target} out of range for {len(sinr_db)} UEs')
        return sinr_db

    def slot_weights(self, n: int) -> tuple:
        """``(folded, divisors)`` for ``n`` UEs, cached.

        ``folded`` (N, A+1, H) is ``[W_0, G_0 .. G_{N-2}]``: condition slot ``1 + k`` holds
        position ``k mod (N-1)``, so the slot weights are summed per position (block by block,
        in float64); ``divisors`` (N,) is the rate split of slot 0 (1) and each position.
        """
        if n in self._slot_cache:
            self._slot_cache.move_to_end(n)
            return self._slot_cache[n]
        check_ues(n, self.n_slots)
        cond = self.w_slots[1:]
        g = np.zeros((n - 1,) + cond.shape[1:], np.float64)
        for lo in range(0, len(cond), n - 1):
            block = cond[lo:lo + n - 1]
            g[:len(block)] += block
        folded = np.empty((n,) + cond.shape[1:], np.float32)
        folded[0] = self.w_slots[0]
        folded[1:] = g
        entry = (flush_subnormals(folded), rate_divisors(n, self.n_slots)[:n].copy())
        self._slot_cache[n] = entry
        if len(self._slot_cache) > SLOT_CACHE_SIZE:
            self._slot_cache.popitem(last=False)
        return entry


class NumpyAtcnn(AtcnnWeights):
    """ATCNN deciding one target UE at a time with numpy matrix products (float32)."""

    def logits_one(self, sinr_db, rates_mbps, target: int) -> np.ndarray:
        """Logits (A,) of UE ``target`` given every UE's SINR (N, A) dB and rate (N,) Mbps."""
        sinr_db = self.check_snapshot(sinr_db, target)
        n = len(sinr_db)
        folded, divisors = self.slot_weights(n)
        # rows in slot order [target, 0 .. target-1, target+1 .. n-1], cast to float32 on
        # assignment, then normalised in place (the same float32 operations as a gather)
        x = np.empty((n, self.user_dim), np.float32)
        snr = x[:, :-1]
        snr[0] = sinr_db[target]
        snr[1:target + 1] = sinr_db[:target]
        snr[target + 1:] = sinr_db[target + 1:]
        snr -= _SNR_MIN
        snr /= _SNR_SPAN
        rates_mbps = np.asarray(rates_mbps)
        rates = np.empty(n, np.float32)
        rates[0] = rates_mbps[target]
        rates[1:target + 1] = rates_mbps[:target]
        rates[target + 1:] = rates_mbps[target + 1:]
        rates /= divisors
        x[:, -1] = np.log10(rates) / _RATE_SCALE
        (_, b1), (w2, b2), (w3, b3) = self.layers
        h1 = x.reshape(-1) @ folded.reshape(n * self.user_dim, -1) + b1
        h2 = np.maximum(np.maximum(h1, 0.0) @ w2 + b2, 0.0)
        h3 = np.maximum(h2 @ w3 + b3, 0.0)
        return (x[0] @ self.w_target) @ self.comb_target + h3 @ self.comb_cond

    def decide_one(self, sinr_db, rates_mbps, target: int) -> int:
        """Host AP of UE ``target`` (the argmax of its logits)."""
        return int(np.argmax(self.logits_one(sinr_db, rates_mbps, target)))
