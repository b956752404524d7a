"""ATCNN inference in numpy (no torch): one target UE or every UE of a snapshot.

BatchNorm is folded into the linear layers at load time. The first layer exploits the mirror
structure (:mod:`mirror`): for ``N`` UEs, condition slot ``1 + k`` holds condition position
``j = k mod (N-1)``, so its weight blocks sum to ``G_j`` (cached per ``N``) and

    h_t = b + W_0 x_t + sum_{j<t} G_j x(j, d_j) + sum_{j>=t} G_j x(j+1, d_j),

where ``x(u, d)`` is UE ``u``'s normalised feature with its rate divided by ``d_j``. For all
targets at once the two sums are a prefix and a suffix sum over ``j``: ``2 (N-1)`` block
products instead of ``N`` dense ``1800 x 512`` products. :meth:`AtcnnModel.dense_probabilities`
is the plain dense forward the structured paths are tested against.
"""

import collections

import numpy as np

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning import model_files
from hlwnet_ros.learning.mirror import (RATE_MAX_MBPS, SNR_MAX_DB, SNR_MIN_DB, check_ues,
                                        mirror_input, normalise_rate, normalise_snr,
                                        rate_divisors)
from hlwnet_ros.learning.atcnn_kernels import (add_rows_matmul, first_layer_sums,
                                               one_target_logits)

KIND = 'atcnn'
#: Condition layers of the network (Linear + BN + ReLU each).
N_COND_LAYERS = 3
#: How many per-N folded first-layer matrices to keep.
G_CACHE_SIZE = 8
RATE_SCALE = np.float32(np.log10(RATE_MAX_MBPS))


def fold_batchnorm(arrays: dict) -> list:
    """``[(W (in, out), b (out,)), ...]`` of the condition layers with BN folded in."""
    eps = float(arrays['bn_eps'])
    layers = []
    for k in range(N_COND_LAYERS):
        w = arrays[f'cond{k}_weight'].astype(np.float64)
        scale = arrays[f'bn{k}_weight'] / np.sqrt(arrays[f'bn{k}_var'].astype(np.float64) + eps)
        bias = (arrays[f'cond{k}_bias'] - arrays[f'bn{k}_mean']) * scale + arrays[f'bn{k}_bias']
        layers.append((np.ascontiguousarray((w * scale[:, None]).T, dtype=np.float32),
                       bias.astype(np.float32)))
    return layers


class AtcnnModel:
    """A trained ATCNN: host-AP decisions from SINR (dB) and data rates (Mbps)."""

    def __init__(self, arrays: dict, meta: dict, path=None):
        self.meta, self.path = meta, path
        self.n_aps = arrays['combiner_weight'].shape[0]
        self.user_dim = self.n_aps + 1
        self.n_slots = arrays['cond0_weight'].shape[1] // self.user_dim
        self.layers = fold_batchnorm(arrays)
        w1 = self.layers[0][0]
        self.w_slots = w1.reshape(self.n_slots, self.user_dim, -1)
        self.w_target = np.ascontiguousarray(arrays['target_weight'].T, dtype=np.float32)
        comb = arrays['combiner_weight'].T.astype(np.float32)
        self.comb_target = np.ascontiguousarray(comb[:self.user_dim])
        self.comb_cond = np.ascontiguousarray(comb[self.user_dim:])
        self._g_cache = collections.OrderedDict()
        self._consts = np.array([SNR_MIN_DB, SNR_MAX_DB - SNR_MIN_DB, RATE_SCALE], np.float32)

    @classmethod
    def load(cls, path=None, scenario=None) -> 'AtcnnModel':
        """Load a model file; ``path=None`` picks the shipped model of the scenario's preset.

        Raises:
            ModelFileError: missing, corrupt or incomplete file, or a scenario-hash mismatch
                (naming the file and both hashes).
        """
        if path is None:
            path = model_files.shipped_model_path(KIND, scenario.name if scenario else 'ji2024')
        arrays, meta = model_files.load_model(path, KIND, scenario)
        names = [f'{p}{k}_{s}' for k in range(N_COND_LAYERS)
                 for p, s in [('cond', 'weight'), ('cond', 'bias'), ('bn', 'weight'),
                              ('bn', 'bias'), ('bn', 'mean'), ('bn', 'var')]]
        model_files.require_arrays(arrays, names + ['bn_eps', 'target_weight',
                                                    'combiner_weight'], path)
        try:
            return cls(arrays, meta, path)
        except (ValueError, IndexError) as exc:
            raise ModelFileError(f'model file {path} has inconsistent array shapes: '
                                 f'{exc}') from None

    # --- public decisions ---------------------------------------------------------------
    def probabilities_all(self, sinr_db, rates_mbps) -> np.ndarray:
        """Softmax output (N, A) with every UE as target (structured, batched)."""
        snr_n, rate_raw = self._features(sinr_db, rates_mbps)
        h = self._first_layer_all(snr_n, rate_raw)
        x_target = np.concatenate([snr_n, normalise_rate(rate_raw)[:, None]], axis=1)
        return self._head(h, x_target)

    def decide_all(self, sinr_db, rates_mbps) -> np.ndarray:
        """Host AP (N,) of every UE, each decided as the target (batched)."""
        return np.argmax(self.probabilities_all(sinr_db, rates_mbps), axis=1)

    def probabilities_one(self, sinr_db, rates_mbps, target: int) -> np.ndarray:
        """Softmax output (A,) for one target UE (one fused sparse pass, see module doc)."""
        logits = self._logits_one(sinr_db, rates_mbps, target)
        e = np.exp(logits - logits.max())
        return e / e.sum()

    def decide_one(self, sinr_db, rates_mbps, target: int) -> int:
        """Host AP of UE ``target`` given every UE's SINR and rate."""
        return int(np.argmax(self._logits_one(sinr_db, rates_mbps, target)))

    def dense_probabilities(self, inputs) -> np.ndarray:
        """Plain forward of mirrored normalised ``inputs`` (B, M, A + 1) -> (B, A)."""
        x = np.asarray(inputs, np.float32)
        h = x.reshape(len(x), -1) @ self.layers[0][0] + self.layers[0][1]
        return self._head(h, x[:, 0])

    def dense_probabilities_one(self, sinr_db, rates_mbps, target: int) -> np.ndarray:
        """Dense forward of one target (reference path): mirror, then full matvec."""
        x = mirror_input(sinr_db, rates_mbps, target, self.n_slots)
        return self.dense_probabilities(x[None])[0]

    # --- internals ------------------------------------------------------------------------
    def _logits_one(self, sinr_db, rates_mbps, target: int) -> np.ndarray:
        sinr_db = np.asarray(sinr_db)
        n = len(sinr_db)
        if sinr_db.ndim != 2 or sinr_db.shape[1] != self.n_aps:
            raise ValueError(f'sinr_db must be (N, {self.n_aps}), got {sinr_db.shape}')
        if not 0 <= target < n:
            raise IndexError(f'target {target} out of range for {n} UEs')
        if n not in self._g_cache:
            check_ues(n, self.n_slots)
        folded, div = self._slot_weights(n)
        (_, b1), (w2, b2), (w3, b3) = self.layers
        return one_target_logits(sinr_db, np.asarray(rates_mbps), int(target), self._consts,
                                 div, folded, b1, w2, b2, w3, b3, self.w_target,
                                 self.comb_target, self.comb_cond)

    def _features(self, sinr_db, rates_mbps):
        sinr_db = np.asarray(sinr_db)
        if sinr_db.ndim != 2 or sinr_db.shape[1] != self.n_aps:
            raise ValueError(f'sinr_db must be (N, {self.n_aps}), got {sinr_db.shape}')
        check_ues(len(sinr_db), self.n_slots)
        return normalise_snr(sinr_db), np.asarray(rates_mbps, np.float32)

    def _slot_weights(self, n: int) -> tuple:
        """``(folded, divisors)`` for ``n`` UEs, cached.

        ``folded`` (N, A+1, H) is ``[W_0, G_0 .. G_{N-2}]``: the slot weights summed per
        condition position; ``divisors`` (N,) the rate split of slot 0 (1) and each position.
        """
        if n in self._g_cache:
            self._g_cache.move_to_end(n)
            return self._g_cache[n]
        cond = self.w_slots[1:]
        reps = -(-len(cond) // (n - 1))
        pad = np.zeros((reps * (n - 1),) + cond.shape[1:], np.float64)
        pad[:len(cond)] = cond
        g = pad.reshape(reps, n - 1, *cond.shape[1:]).sum(axis=0)
        folded = np.concatenate([self.w_slots[:1], g]).astype(np.float32)
        self._g_cache[n] = (folded, rate_divisors(n, self.n_slots)[:n].copy())
        if len(self._g_cache) > G_CACHE_SIZE:
            self._g_cache.popitem(last=False)
        return self._g_cache[n]

    def _first_layer_all(self, snr_n, rate_raw) -> np.ndarray:
        """Pre-activations (N, H) of the first layer for every target (prefix/suffix sums)."""
        n = len(snr_n)
        folded, div = self._slot_weights(n)
        div = div[1:]
        # x(j, d_j) and x(j+1, d_j) for condition positions j = 0 .. N-2
        pair = np.empty((n - 1, 2, self.user_dim), np.float32)
        pair[:, 0, :-1], pair[:, 1, :-1] = snr_n[:-1], snr_n[1:]
        pair[:, 0, -1] = normalise_rate(rate_raw[:-1] / div)
        pair[:, 1, -1] = normalise_rate(rate_raw[1:] / div)
        h = first_layer_sums(pair, folded[1:], np.empty((n, folded.shape[2]), np.float32))
        x_t = np.concatenate([snr_n, normalise_rate(rate_raw)[:, None]], axis=1)
        return add_rows_matmul(x_t, folded[0], self.layers[0][1], h)

    def _head(self, h, x_target) -> np.ndarray:
        """Layers 2..3 of the condition branch, the target branch, combiner and softmax.

        These are BLAS calls: run decision processes with one BLAS thread (as the node
        launcher and the experiment runner do); a multi-threaded BLAS on a busy host can
        spend milliseconds waiting for its threads.
        """
        a = np.maximum(h, 0.0)
        for w, b in self.layers[1:]:
            a = np.maximum(a @ w + b, 0.0)
        logits = (x_target @ self.w_target) @ self.comb_target + a @ self.comb_cond
        logits -= logits.max(axis=1, keepdims=True)
        e = np.exp(logits)
        return e / e.sum(axis=1, keepdims=True)
