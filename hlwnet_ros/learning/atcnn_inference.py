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

import numpy as np
from threadpoolctl import ThreadpoolController

from hlwnet_ros.learning.atcnn_kernels import (add_rows_matmul, first_layer_sums,
                                               one_target_logits)
from hlwnet_ros.learning.atcnn_numpy import KIND, N_COND_LAYERS, AtcnnWeights
from hlwnet_ros.learning.mirror import (RATE_MAX_MBPS, SNR_MAX_DB, SNR_MIN_DB, mirror_input,
                                        normalise_rate, normalise_snr)

__all__ = ['AtcnnModel', 'KIND', 'N_COND_LAYERS']

RATE_SCALE = np.float32(np.log10(RATE_MAX_MBPS))


class AtcnnModel(AtcnnWeights):
    """A trained ATCNN: host-AP decisions from SINR (dB) and data rates (Mbps).

    Load it with :meth:`AtcnnModel.load` (inherited: the file checks and weight folding live
    in :class:`~hlwnet_ros.learning.atcnn_numpy.AtcnnWeights`).
    """

    def __init__(self, arrays: dict, meta=None, path=None):
        super().__init__(arrays, meta, path)
        self._blas = ThreadpoolController()
        self._consts = np.array([SNR_MIN_DB, SNR_MAX_DB - SNR_MIN_DB, RATE_SCALE], np.float32)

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
        sinr_db = self.check_snapshot(sinr_db, target)
        folded, div = self.slot_weights(len(sinr_db))
        (_, b1), (w2, b2), (w3, b3) = self.layers
        return one_target_logits(sinr_db, np.asarray(rates_mbps), int(target), self._consts,
                                 div, folded, b1, w2, b2, w3, b3, self.w_target,
                                 self.comb_target, self.comb_cond)

    def _features(self, sinr_db, rates_mbps):
        sinr_db = self.check_snapshot(sinr_db)
        self.slot_weights(len(sinr_db))  # validates the UE count
        return normalise_snr(sinr_db), np.asarray(rates_mbps, np.float32)

    def _first_layer_all(self, snr_n, rate_raw) -> np.ndarray:
        """Pre-activations (N, H) of the first layer for every target (prefix/suffix sums)."""
        n = len(snr_n)
        folded, div = self.slot_weights(n)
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

        The BLAS calls run on one thread: small products gain nothing from more, and a
        multi-threaded BLAS on a busy host spends milliseconds waiting for its threads.
        """
        with self._blas.limit(limits=1, user_api='blas'):
            a = np.maximum(h, 0.0)
            for w, b in self.layers[1:]:
                a = np.maximum(a @ w + b, 0.0)
        logits = (x_target @ self.w_target) @ self.comb_target + a @ self.comb_cond
        logits -= logits.max(axis=1, keepdims=True)
        e = np.exp(logits)
        return e / e.sum(axis=1, keepdims=True)
