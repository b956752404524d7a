"""The MSNNs an access point serves, evaluated in plain Python floats (no numba).

Same files, checks and arithmetic as :class:`~hlwnet_ros.learning.msnn_inference.MsnnModel`
(``T = clip(scale * sigmoid(w3 relu(w2 relu(w1 z + b1) + b2) + b3), lo, hi)``), in the
order of its single-sample kernel; the 3-16-4-1 network costs a few microseconds in
Python, and the AP process stays free of numba.
"""

import math
from pathlib import Path

import numpy as np

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning.model_files import MODELS_DIR, load_model, require_arrays
from hlwnet_ros.learning.msnn_features import FEATURES

KIND = 'msnn'
ARRAYS = ('w1', 'b1', 'w2', 'b2', 'w3', 'b3')
#: Largest argument of math.exp that does not overflow (a float64 limit).
MAX_EXP_ARG = 709.0


def model_file(folder, criterion: str, ap_type: int) -> Path:
    """Path of the MSNN of ``ap_type`` (as ``msnn_inference.model_name``)."""
    return Path(folder if folder is not None else MODELS_DIR) / \
        f'msnn_{criterion}_type{ap_type}.npz'


class PyMsnn:
    """One per-AP-type MSNN: ``interval_s(sinr_db, theta_rad, speed_mps)``."""

    def __init__(self, arrays: dict, meta: dict, path):
        require_arrays(arrays, ARRAYS, path)
        features = tuple(meta.get('features', FEATURES))
        if features != FEATURES:
            raise ModelFileError(f'model file {path} takes inputs {features}, expected '
                                 f'{FEATURES}')
        self.w1 = np.asarray(arrays['w1'], dtype=np.float64).tolist()
        self.b1 = np.asarray(arrays['b1'], dtype=np.float64).tolist()
        self.w2t = np.asarray(arrays['w2'], dtype=np.float64).T.tolist()
        self.b2 = np.asarray(arrays['b2'], dtype=np.float64).tolist()
        self.w3 = np.asarray(arrays['w3'], dtype=np.float64).reshape(-1).tolist()
        self.b3 = float(np.asarray(arrays['b3']).reshape(-1)[0])
        if len(self.w1) != len(self.w2t) or len(self.w3) != len(self.b2) or \
                any(len(row) != len(FEATURES) for row in self.w1):
            raise ModelFileError(f'model file {path}: layer shapes do not fit a '
                                 f'{len(FEATURES)}-input MSNN')
        self.scale_s = float(meta.get('output_scale_s', 2.0))
        self.min_s = float(meta.get('min_interval_s', 0.01))
        self.max_s = float(meta.get('max_interval_s', 2.0))
        self.ap_type = int(meta.get('ap_type', 0))
        self.criterion = meta.get('criterion')

    @classmethod
    def load(cls, criterion: str, ap_type: int, folder=None, scenario=None) -> 'PyMsnn':
        """Load the MSNN of ``ap_type`` and ``criterion`` (ModelFileError names the file)."""
        path = model_file(folder, criterion, ap_type)
        arrays, meta = load_model(path, KIND, scenario)
        model = cls(arrays, meta, path)
        if model.criterion != criterion or model.ap_type != ap_type:
            raise ModelFileError(f'model file {path} holds criterion {model.criterion!r} type '
                                 f'{model.ap_type}, expected {criterion!r} type {ap_type}')
        return model

    def interval_s(self, *features: float) -> float:
        """Next update interval, seconds, for raw features [SINR dB, theta rad, speed m/s]."""
        g = list(self.b2)
        for i, row in enumerate(self.w1):
            v = self.b1[i]
            for c, x in enumerate(features):
                v += row[c] * x
            if v > 0.0:
                w2_row = self.w2t[i]
                for j in range(len(g)):
                    g[j] += w2_row[j] * v
        z = self.b3
        for j, gj in enumerate(g):
            if gj > 0.0:
                z += self.w3[j] * gj
        # exp overflows where numba's gives inf: the sigmoid is then 0 (clipped to min_s)
        denominator = 1.0 + math.exp(-z) if z > -MAX_EXP_ARG else math.inf
        return min(max(self.scale_s / denominator, self.min_s), self.max_s)
