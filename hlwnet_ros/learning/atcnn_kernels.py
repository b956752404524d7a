"""Numba kernels of the ATCNN first layer (see :mod:`atcnn_inference`).

The kernels read each weight row once and skip zero inputs: about 40 % of the normalised
SNR inputs are exactly 0 (SINR clipped at -20 dB), so a sparse matvec reads fewer bytes than
a dense BLAS call, which is memory-bound for a 1800 x 512 float32 matrix.
"""

import numba
import numpy as np


@numba.njit(cache=True, fastmath=True)
def first_layer_sums(pair, g, out):
    """Prefix/suffix block sums of the mirrored first layer, for every target at once.

    With ``P_j = pair[j, 0] @ g[j]`` and ``Q_j = pair[j, 1] @ g[j]`` (``pair`` (J, 2, F),
    ``g`` (J, F, H)), sets ``out[t] = sum_{j<t} P_j + sum_{j>=t} Q_j`` for t = 0 .. J
    (``out`` (J + 1, H)). Each block of ``g`` is read once.
    """
    n_blocks, n_feat, n_hidden = g.shape
    acc = np.zeros(n_hidden, np.float32)
    q = np.zeros((n_blocks, n_hidden), np.float32)
    out[0, :] = 0.0
    for j in range(n_blocks):
        qj = q[j]
        for f in range(n_feat):
            v0 = pair[j, 0, f]
            v1 = pair[j, 1, f]
            gf = g[j, f]
            if v0 != 0.0:
                for h in range(n_hidden):
                    acc[h] += v0 * gf[h]
            if v1 != 0.0:
                for h in range(n_hidden):
                    qj[h] += v1 * gf[h]
        out[j + 1, :] = acc
    acc[:] = 0.0
    for j in range(n_blocks - 1, -1, -1):
        for h in range(n_hidden):
            acc[h] += q[j, h]
            out[j, h] += acc[h]
    return out


@numba.njit(cache=True, fastmath=True)
def add_rows_matmul(x, w, bias, out):
    """``out += x @ w + bias`` row by row, skipping zero entries of ``x`` (no BLAS threads)."""
    for n in range(x.shape[0]):
        row = out[n]
        for h in range(w.shape[1]):
            row[h] += bias[h]
        for i in range(x.shape[1]):
            v = x[n, i]
            if v != 0.0:
                for h in range(w.shape[1]):
                    row[h] += v * w[i, h]
    return out


@numba.njit(cache=True, fastmath=True)
def relu_matvec(a, w, bias, out):
    """``out = relu(relu(a) @ w + bias)`` for one vector, skipping the zeros of ``relu(a)``."""
    out[:] = bias
    for i in range(a.shape[0]):
        v = a[i]
        if v > 0.0:
            for h in range(w.shape[1]):
                out[h] += v * w[i, h]
    for h in range(out.shape[0]):
        if out[h] < 0.0:
            out[h] = 0.0
    return out


@numba.njit(cache=True, fastmath=True)
def one_target_logits(sinr_db, rates_mbps, target, consts, divisors, folded, bias1, w2, b2,
                      w3, b3, w_target, comb_target, comb_cond):
    """Logits (A,) of one target: normalisation, sparse first layer and head in one pass.

    Args:
        sinr_db: (N, A) clipped SINR, dB (any float dtype).
        rates_mbps: (N,) data rates, Mbps.
        target: the target UE.
        consts: ``[snr_min_db, snr_span_db, log10(rate_max)]`` float32.
        divisors: (N,) rate divisors of slot 0 and the condition positions.
        folded: (N, A + 1, H1) folded slot weights.
        bias1: (H1,) BN-folded first-layer bias.
        w2: (H1, H2) BN-folded second layer, (in, out).
        b2: (H2,) its bias.
        w3: (H2, A + 1) BN-folded third layer.
        b3: (A + 1,) its bias.
        w_target: (A + 1, A + 1) target branch.
        comb_target: (A + 1, A) combiner rows of the target branch.
        comb_cond: (A + 1, A) combiner rows of the condition branch.
    """
    n, n_aps = sinr_db.shape
    snr_min, snr_span, rate_scale = consts[0], consts[1], consts[2]
    h1 = bias1.copy()
    x_t = np.empty(n_aps + 1, np.float32)
    for slot in range(n):
        u = target if slot == 0 else (slot - 1 if slot - 1 < target else slot)
        g = folded[slot]
        for a in range(n_aps):
            v = (np.float32(sinr_db[u, a]) - snr_min) / snr_span
            if slot == 0:
                x_t[a] = v
            if v != 0.0:
                for h in range(h1.shape[0]):
                    h1[h] += v * g[a, h]
        v = np.float32(np.log10(np.float32(rates_mbps[u]) / divisors[slot])) / rate_scale
        if slot == 0:
            x_t[n_aps] = v
        for h in range(h1.shape[0]):
            h1[h] += v * g[n_aps, h]
    h2 = relu_matvec(h1, w2, b2, np.empty_like(b2))
    h3 = relu_matvec(h2, w3, b3, np.empty_like(b3))
    t = np.zeros(n_aps + 1, np.float32)
    for i in range(n_aps + 1):
        for k in range(n_aps + 1):
            t[k] += x_t[i] * w_target[i, k]
    logits = np.zeros(comb_target.shape[1], np.float32)
    for i in range(n_aps + 1):
        for k in range(logits.shape[0]):
            logits[k] += t[i] * comb_target[i, k] + h3[i] * comb_cond[i, k]
    return logits
