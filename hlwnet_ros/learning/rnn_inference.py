"""RNN interval inference in numpy: T = 2 s * sigmoid(RNN(window)), clipped (MODEL.md §8.4).

A model file (``kind = 'rnn'``, :mod:`hlwnet_ros.learning.model_files`) holds per layer
``w_ih{l}`` (H, F or H), ``w_hh{l}`` (H, H), ``b{l}`` (H,) and the head ``w_out`` (1, H),
``b_out`` (1,), on raw features (:mod:`hlwnet_ros.learning.rnn_torch` folds the input
normalisation). Each step of each layer is ``h = tanh(W_ih x + W_hh h + b)``; the interval
comes from the top layer's state after the window's last step. The hidden state can be
passed in and is returned, so a caller may carry it from one call to the next (the
authors' inference did; their single state shared by every UE is kept per UE here).

The input window (:func:`window_features`, shared with training through
:mod:`rnn_dataset`) is reconstructed from the UE's state at the update instant: its
positions over the last 90 ms at its current velocity, clipped into the room, the SINR to
the host at each, the movement angle and the speed.
"""

from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning.model_files import MODELS_DIR, load_model, require_arrays
from hlwnet_ros.learning.msnn_features import movement_angle

KIND = 'rnn'
#: Steps in one RNN input window.
WINDOW = 10
#: Input features per step, in order.
FEATURES = ('sinr_db', 'theta_rad', 'speed_mps')


def window_positions(positions, velocities, step_s: float, room_xy, window: int = WINDOW):
    """(N, W, 2) positions at t - (W-1-i) * step_s at the current velocity, in the room."""
    lag = (np.arange(window) - (window - 1)) * step_s           # -(W-1)dt .. 0
    past = positions[:, None, :] + lag[None, :, None] * velocities[:, None, :]
    return np.clip(past, 0.0, np.asarray(room_xy, dtype=float))


def window_features(channel, positions, velocities, hosts, ap_xy, scenario,
                    window: int = WINDOW) -> np.ndarray:
    """(N, W, 3) RNN input windows of N UEs against their hosts (module docstring).

    Args:
        channel: an object with ``sinr_db(xy (M, 2)) -> (M, A)``.
        positions: (N, 2) current positions, metres.
        velocities: (N, 2) current velocities, m/s.
        hosts: (N,) host AP of each UE.
        ap_xy: (A, 2+) AP positions, metres.
        scenario: the scenario (step and room size).
        window: steps per window.
    """
    positions = np.asarray(positions, dtype=float)
    velocities = np.asarray(velocities, dtype=float)
    hosts = np.asarray(hosts, dtype=np.int64)
    n = len(hosts)
    room = (scenario.room_length_m, scenario.room_width_m)
    past = window_positions(positions, velocities, scenario.step_s, room, window)
    sinr = np.asarray(channel.sinr_db(past.reshape(-1, 2)), dtype=float).reshape(n, window, -1)
    out = np.empty((n, window, len(FEATURES)))
    out[:, :, 0] = np.take_along_axis(sinr, hosts[:, None, None], axis=2)[:, :, 0]
    host_xy = np.repeat(np.asarray(ap_xy, dtype=float)[hosts, :2], window, axis=0)
    vel = np.repeat(velocities, window, axis=0)
    out[:, :, 1] = movement_angle(past.reshape(-1, 2), vel, host_xy).reshape(n, window)
    out[:, :, 2] = np.hypot(velocities[:, 0], velocities[:, 1])[:, None]
    return out


class RnnModel:
    """One exported interval RNN (batched numpy forward)."""

    def __init__(self, arrays: dict, meta: dict, path=None):
        """Wrap exported arrays; :class:`ModelFileError` on inconsistent shapes."""
        where = path if path is not None else '<in-memory RNN>'
        self.path, self.meta = path, dict(meta)
        self.layers = int(meta.get('layers', 0))
        names = [f'{p}{k}' for k in range(self.layers) for p in ('w_ih', 'w_hh', 'b')]
        require_arrays(arrays, names + ['w_out', 'b_out'], where)
        self.w_ih = [np.ascontiguousarray(arrays[f'w_ih{k}'].T, float) for k in range(self.layers)]
        self.w_hh = [np.ascontiguousarray(arrays[f'w_hh{k}'].T, float) for k in range(self.layers)]
        self.b = [np.asarray(arrays[f'b{k}'], float) for k in range(self.layers)]
        self.w_out = np.asarray(arrays['w_out'], float).reshape(-1)
        self.b_out = float(np.asarray(arrays['b_out']).reshape(-1)[0])
        self.hidden = self.w_out.shape[0]
        if self.layers < 1 or any(w.shape != (self.hidden, self.hidden) for w in self.w_hh):
            raise ModelFileError(f'model file {where}: layer shapes do not fit a '
                                 f'{self.layers}-layer RNN of width {self.hidden}')
        self.n_inputs = self.w_ih[0].shape[0]
        self.scale_s = float(meta.get('output_scale_s', 2.0))
        self.min_s = float(meta.get('min_interval_s', 0.01))
        self.max_s = float(meta.get('max_interval_s', 2.0))
        self.window = int(meta.get('window', 10))

    @classmethod
    def load(cls, path=None, scenario=None) -> 'RnnModel':
        """Read a model file (default: the shipped ``rnn_<scenario>.npz``)."""
        if path is None:
            name = scenario.name if scenario is not None else 'ji2024'
            path = Path(MODELS_DIR) / f'rnn_{name}.npz'
        arrays, meta = load_model(path, KIND, scenario)
        return cls(arrays, meta, path)

    def initial_state(self, n: int) -> np.ndarray:
        """(L, n, H) zero hidden state."""
        return np.zeros((self.layers, n, self.hidden))

    def predict(self, windows: np.ndarray, h0: np.ndarray = None) -> tuple:
        """``(intervals (N,) seconds, h (L, N, H))`` for raw windows (N, W, F).

        Args:
            windows: (N, W, F) raw features, oldest step first.
            h0: (L, N, H) initial hidden state (default zeros).
        """
        x = np.asarray(windows, dtype=float)
        if x.ndim != 3 or x.shape[2] != self.n_inputs:
            raise ValueError(f'windows must be (N, W, {self.n_inputs}), got {x.shape}')
        h = self.initial_state(len(x)) if h0 is None else np.array(h0, dtype=float)
        for t in range(x.shape[1]):
            inp = x[:, t]
            for k in range(self.layers):
                h[k] = np.tanh(inp @ self.w_ih[k] + h[k] @ self.w_hh[k] + self.b[k])
                inp = h[k]
        z = h[-1] @ self.w_out + self.b_out
        out = self.scale_s / (1.0 + np.exp(-z))
        return np.clip(out, self.min_s, self.max_s), h
