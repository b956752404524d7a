"""The numba-free ATCNN path: NumpyAtcnn's input building, one BLAS thread, no numba call."""

import subprocess
import sys

import numpy as np
import pytest

from hlwnet_ros.learning.atcnn_numpy import NumpyAtcnn
from hlwnet_ros.learning.blas_threads import OneBlasThread, _blas_controllers
from hlwnet_ros.learning.mirror import RATE_MAX_MBPS, SNR_MAX_DB, SNR_MIN_DB
from hlwnet_ros.scenario import PRESETS

SC = PRESETS['ji2024']


@pytest.fixture(scope='module')
def model():
    return NumpyAtcnn.load(None, SC)


def _gathered_logits(model, sinr_db, rates_mbps, target):
    """The forward with the input built by one gather (the earlier implementation)."""
    n = len(sinr_db)
    folded, divisors = model.slot_weights(n)
    order = np.r_[target, np.arange(target), np.arange(target + 1, n)]
    x = np.empty((n, model.user_dim), np.float32)
    x[:, :-1] = (np.asarray(sinr_db)[order].astype(np.float32) - np.float32(SNR_MIN_DB)) \
        / np.float32(SNR_MAX_DB - SNR_MIN_DB)
    rates = np.asarray(rates_mbps)[order].astype(np.float32)
    x[:, -1] = np.log10(rates / divisors) / np.float32(np.log10(RATE_MAX_MBPS))
    (_, b1), (w2, b2), (w3, b3) = model.layers
    h1 = x.reshape(-1) @ folded.reshape(n * model.user_dim, -1) + b1
    h2 = np.maximum(np.maximum(h1, 0.0) @ w2 + b2, 0.0)
    h3 = np.maximum(h2 @ w3 + b3, 0.0)
    return (x[0] @ model.w_target) @ model.comb_target + h3 @ model.comb_cond


@pytest.mark.parametrize('n', [2, 3, 20, 50, 100])
def test_logits_equal_the_gathered_input_bitwise(model, n):
    """Slice-built input rows give bit for bit the gathered forward, on one BLAS thread too."""
    rng = np.random.default_rng(n)
    sinr = rng.uniform(-20.0, 70.0, (n, SC.n_aps))
    sinr[rng.random(sinr.shape) < 0.4] = -20.0
    rates = rng.uniform(1.0, 500.0, n)
    for target in sorted({0, n // 2, n - 1}):
        want = _gathered_logits(model, sinr, rates, target)
        assert np.array_equal(model.logits_one(sinr, rates, target), want)
        with OneBlasThread():
            assert np.array_equal(model.logits_one(sinr, rates, target), want)
        assert np.array_equal(model.logits_one(sinr.astype(np.float32),
                                               rates.astype(np.float32), target), want)


def test_one_blas_thread_sets_and_restores_the_thread_counts():
    libs = _blas_controllers()
    before = [lib.get_num_threads() for lib in libs]
    one = OneBlasThread()
    with one:
        assert all(lib.get_num_threads() == 1 for lib in libs)
        with one:  # nested: still one thread, and the outer block restores
            assert all(lib.get_num_threads() == 1 for lib in libs)
        assert all(lib.get_num_threads() == 1 for lib in libs)
    assert [lib.get_num_threads() for lib in libs] == before
    with pytest.raises(RuntimeError):
        with one:
            raise RuntimeError('restored on errors too')
    assert [lib.get_num_threads() for lib in libs] == before


def test_ms_atcnn_engine_run_calls_no_numba_function(repo_root):
    """A fresh process's first numba call costs ~0.5 s: the ms-atcnn engine path makes none."""
    code = '\n'.join([
        'import sys',
        'from hlwnet_ros.engine.run_config import RunConfig',
        'from hlwnet_ros.engine.simulation import run_trial',
        "run_trial(RunConfig(policy='ms-atcnn', ues=12, duration_s=0.5, speed_mps=5.0), 1)",
        'from numba.core.dispatcher import Dispatcher',
        "used = [f'{m.__name__}.{k}' for m in list(sys.modules.values())",
        "        if getattr(m, '__name__', '').startswith('hlwnet_ros')",
        '        for k, v in vars(m).items() if isinstance(v, Dispatcher) and v.signatures]',
        "print('USED', used)",
    ])
    out = subprocess.run([sys.executable, '-c', code], cwd=repo_root, capture_output=True,
                         text=True, timeout=120, check=True)
    assert 'USED []' in out.stdout, out.stdout + out.stderr
