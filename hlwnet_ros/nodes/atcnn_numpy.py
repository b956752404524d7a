"""ATCNN decisions for one target UE in plain numpy: the UE agent's copy of the model.

:class:`~hlwnet_ros.learning.atcnn_inference.AtcnnModel` runs its first layer in numba
kernels; importing numba would add about 120 MB to every UE agent process (80 MB budget).
This class loads the same model file with the same checks, folds BatchNorm the same way and
evaluates the same network with numpy matrix products in float32. Only the summation order
differs, so logits agree to float32 rounding; the tests compare the decisions with
``AtcnnModel.decide_one`` on recorded snapshots.
"""

import collections

import numpy as np

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning import model_files
from hlwnet_ros.learning.mirror import (RATE_MAX_MBPS, SNR_MAX_DB, SNR_MIN_DB, check_ues,
                                        rate_divisors)

KIND = 'atcnn'
N_COND_LAYERS = 3
#: Folded first-layer matrices kept (one per UE count).
CACHE_SIZE = 4
#: Output rows folded at a time (bounds the float64 temporaries).
FOLD_ROWS = 64


def fold_batchnorm(arrays: dict) -> list:
    """``[(W (in, out), b (out,)), ...]``: the condition layers with BatchNorm folded in.

    The arithmetic of ``atcnn_inference.fold_batchnorm`` (float64, then float32), done a
    block of output rows at a time so the agent's peak memory stays low.
    """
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
        layers.append((folded, bias.astype(np.float32)))
    return layers


class NumpyAtcnn:
    """A trained ATCNN deciding one target UE at a time (no numba, no torch)."""

    def __init__(self, arrays: dict, path=None):
        self.path = path
        self.n_aps = arrays['combiner_weight'].shape[0]
        self.user_dim = self.n_aps + 1
        self.n_slots = arrays['cond0_weight'].shape[1] // self.user_dim
        self.layers = fold_batchnorm(arrays)
        self.w_slots = self.layers[0][0].reshape(self.n_slots, self.user_dim, -1)
        self.w_target = np.ascontiguousarray(arrays['target_weight'].T, dtype=np.float32)
        comb = arrays['combiner_weight'].T.astype(np.float32)
        self.comb_target = np.ascontiguousarray(comb[:self.user_dim])
        self.comb_cond = np.ascontiguousarray(comb[self.user_dim:])
        self._folded = collections.OrderedDict()

    @classmethod
    def load(cls, path=None, scenario=None) -> 'NumpyAtcnn':
        """Load a model file (default: the shipped model of the scenario's preset).

        Raises:
            ModelFileError: missing, corrupt or incomplete file, or a scenario mismatch.
        """
        if path is None:
            path = model_files.shipped_model_path(KIND, scenario.name if scenario else 'ji2024')
        arrays, _ = model_files.load_model(path, KIND, scenario)
        names = [f'{p}{k}_{s}' for k in range(N_COND_LAYERS)
                 for p, s in [('cond', 'weight'), ('cond', 'bias'), ('bn', 'weight'),
                              ('bn', 'bias'), ('bn', 'mean'), ('bn', 'var')]]
        model_files.require_arrays(arrays, names + ['bn_eps', 'target_weight',
                                                    'combiner_weight'], path)
        try:
            return cls(arrays, path)
        except (ValueError, IndexError) as exc:
            raise ModelFileError(f'model file {path} has inconsistent array shapes: '
                                 f'{exc}') from None

    def logits_one(self, sinr_db, rates_mbps, target: int) -> np.ndarray:
        """Logits (A,) of UE ``target`` given every UE's SINR (N, A) dB and rate (N,) Mbps."""
        sinr_db = np.asarray(sinr_db)
        n = len(sinr_db)
        if sinr_db.ndim != 2 or sinr_db.shape[1] != self.n_aps:
            raise ValueError(f'sinr_db must be (N, {self.n_aps}), got {sinr_db.shape}')
        if not 0 <= target < n:
            raise IndexError(f'target {target} out of range for {n} UEs')
        folded, divisors = self._slot_weights(n)
        order = np.r_[target, np.arange(target), np.arange(target + 1, n)]
        x = np.empty((n, self.user_dim), np.float32)
        x[:, :-1] = (sinr_db[order].astype(np.float32) - np.float32(SNR_MIN_DB)) \
            / np.float32(SNR_MAX_DB - SNR_MIN_DB)
        rates = np.asarray(rates_mbps)[order].astype(np.float32)
        x[:, -1] = np.log10(rates / divisors) / np.float32(np.log10(RATE_MAX_MBPS))
        (_, b1), (w2, b2), (w3, b3) = self.layers
        h1 = x.reshape(-1) @ folded + b1
        h2 = np.maximum(np.maximum(h1, 0.0) @ w2 + b2, 0.0)
        h3 = np.maximum(h2 @ w3 + b3, 0.0)
        return (x[0] @ self.w_target) @ self.comb_target + h3 @ self.comb_cond

    def decide_one(self, sinr_db, rates_mbps, target: int) -> int:
        """Host AP of UE ``target`` (the argmax of its logits)."""
        return int(np.argmax(self.logits_one(sinr_db, rates_mbps, target)))

    def _slot_weights(self, n: int):
        """``(folded (N * (A+1), H), divisors (N,))``: slot weights summed per position."""
        if n in self._folded:
            self._folded.move_to_end(n)
            return self._folded[n]
        check_ues(n, self.n_slots)
        cond = self.w_slots[1:]
        # condition slot 1 + k holds position k mod (N-1): sum the slot weights per position
        # (block by block, as the engine's padded sum over the repetitions adds them)
        folded = np.empty((n,) + cond.shape[1:], np.float32)
        folded[0] = self.w_slots[0]
        g = np.zeros((n - 1,) + cond.shape[1:], np.float64)
        for lo in range(0, len(cond), n - 1):
            block = cond[lo:lo + n - 1]
            g[:len(block)] += block
        folded[1:] = g
        entry = (folded.reshape(n * self.user_dim, -1),
                 rate_divisors(n, self.n_slots)[:n].copy())
        self._folded[n] = entry
        if len(self._folded) > CACHE_SIZE:
            self._folded.popitem(last=False)
        return entry
