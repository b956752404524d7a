"""MSNN inference in numpy/numba: update interval T = MSNN(SINR, theta, speed) (MODEL.md §8.1).

A model file (``kind = 'msnn'``, see :mod:`hlwnet_ros.learning.model_files`) holds the
exported 3-16-4-1 network with the input normalisation and any BatchNorm folded into the
linear layers: ``w1 (16, F)``, ``b1 (16,)``, ``w2 (4, 16)``, ``b2 (4,)``, ``w3 (1, 4)``,
``b3 (1,)``, so

    T = clip(scale * sigmoid(w3 relu(w2 relu(w1 z + b1) + b2) + b3), lo, hi)

on the raw features ``z`` named by ``meta['features']`` (a subset of
:data:`~hlwnet_ros.learning.msnn_features.FEATURES` for the input ablations). The meta also
names the ``criterion`` (``paper`` / ``ji2024``) and the ``ap_type`` (1..4, 0 = the mixed
model). :class:`MsnnSet` bundles the four per-type models of one criterion.

Besides the numba kernels, :meth:`MsnnModel.interval_s` evaluates one sample in plain Python
floats, in the kernels' order of operations (as the access points' ``nodes.msnn_numpy``): the
engine's ``ms-atcnn`` uses it, since the first numba call of a process costs about 0.5 s.
"""

import math
from pathlib import Path

import numba
import numpy as np

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning.model_files import MODELS_DIR, load_model, require_arrays
from hlwnet_ros.learning.msnn_features import FEATURES

KIND = 'msnn'
#: Array names of an exported MSNN.
ARRAYS = ('w1', 'b1', 'w2', 'b2', 'w3', 'b3')
#: AP types with a dedicated model (I..IV); 0 names the mixed model.
AP_TYPES = (1, 2, 3, 4)
MIXED_TYPE = 0
#: Largest argument of ``math.exp`` that does not overflow (float64).
MAX_EXP_ARG = 709.0


def model_name(criterion: str, ap_type: int = MIXED_TYPE, ablation: str = None) -> str:
    """File stem of a shipped model, e.g. ``msnn_paper_type2``, ``msnn_paper_no-sinr_type1``.

    Args:
        criterion: ``'paper'`` or ``'ji2024'``.
        ap_type: 1..4, or 0 for the mixed model (``msnn_paper_mixed``).
        ablation: None, or the removed input as ``'no-sinr'``, ``'no-theta'``, ``'no-speed'``.
    """
    parts = ['msnn', criterion] + ([ablation] if ablation else [])
    parts.append(f'type{ap_type}' if ap_type != MIXED_TYPE else 'mixed')
    return '_'.join(parts)


class MsnnModel:
    """One exported MSNN: numba kernels for one sample and for a batch."""

    def __init__(self, arrays: dict, meta: dict, path=None):
        """Wrap exported arrays; raises :class:`ModelFileError` on inconsistent shapes."""
        self.path = Path(path) if path is not None else None
        self.meta = dict(meta)
        where = path if path is not None else '<in-memory MSNN>'
        require_arrays(arrays, ARRAYS, where)
        self.features = tuple(meta.get('features', FEATURES))
        if not self.features or any(f not in FEATURES for f in self.features):
            raise ModelFileError(f'model file {where} names unknown features {self.features}')
        self.w1 = _f64(arrays['w1'])
        self.b1 = _f64(arrays['b1'])
        self.w2t = np.ascontiguousarray(_f64(arrays['w2']).T)
        self.b2 = _f64(arrays['b2'])
        self.w3 = _f64(arrays['w3']).reshape(-1)
        self.b3 = float(np.asarray(arrays['b3']).reshape(-1)[0])
        n1, n2 = self.w1.shape[0], self.w2t.shape[1]
        shapes_ok = (self.w1.shape == (n1, len(self.features)) and self.b1.shape == (n1,)
                     and self.w2t.shape == (n1, n2) and self.b2.shape == (n2,)
                     and self.w3.shape == (n2,))
        if not shapes_ok:
            raise ModelFileError(f'model file {where}: layer shapes do not fit a '
                                 f'{len(self.features)}-input MSNN')
        self.scale_s = float(meta.get('output_scale_s', 2.0))
        self.min_s = float(meta.get('min_interval_s', 0.01))
        self.max_s = float(meta.get('max_interval_s', 2.0))
        self.ap_type = int(meta.get('ap_type', MIXED_TYPE))
        self.criterion = meta.get('criterion')
        # plain-float copies for interval_s: per first-layer unit (bias, input weights,
        # its layer-2 weights)
        self._units = [(float(b), tuple(w.tolist()), tuple(w2.tolist()))
                       for b, w, w2 in zip(self.b1, self.w1, self.w2t)]
        self._b2 = self.b2.tolist()
        self._w3 = self.w3.tolist()

    @classmethod
    def load(cls, path, scenario=None) -> 'MsnnModel':
        """Read an MSNN model file; :class:`ModelFileError` names a bad file."""
        arrays, meta = load_model(path, KIND, scenario)
        return cls(arrays, meta, path)

    def predict(self, features: np.ndarray) -> np.ndarray:
        """(N,) update intervals in seconds for (N, F) raw features."""
        x = np.ascontiguousarray(features, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.w1.shape[1]:
            raise ValueError(f'features must be (N, {self.w1.shape[1]}), got {x.shape}')
        out = np.empty(len(x))
        return _forward_batch(x, self.w1, self.b1, self.w2t, self.b2, self.w3, self.b3,
                              self.scale_s, self.min_s, self.max_s, out)

    def predict_one(self, *features: float) -> float:
        """Update interval in seconds of one sample given its raw features in order."""
        x = np.array(features, dtype=np.float64)
        return _forward_one(x, self.w1, self.b1, self.w2t, self.b2, self.w3, self.b3,
                            self.scale_s, self.min_s, self.max_s)

    def interval_s(self, *features: float) -> float:
        """:meth:`predict_one` in plain Python floats (no numba call), the same operations.

        About 15 us, against 4 us for the kernel once compiled; but a process that never
        calls numba does not pay its first-call cost (about 0.5 s).
        """
        if len(features) != len(self.features):
            raise ValueError(f'expected {len(self.features)} features, got {len(features)}')
        g = list(self._b2)
        for v, w, w2 in self._units:
            for wc, xc in zip(w, features):
                v += wc * xc
            if v > 0.0:
                for j, wj in enumerate(w2):
                    g[j] += wj * v
        z = self.b3
        for wj, gj in zip(self._w3, g):
            if gj > 0.0:
                z += wj * gj
        # where exp(-z) overflows, numba's gives inf and the sigmoid 0 (clipped to min_s)
        denominator = 1.0 + math.exp(-z) if z > -MAX_EXP_ARG else math.inf
        return min(max(self.scale_s / denominator, self.min_s), self.max_s)


class MsnnSet:
    """The per-AP-type MSNNs of one criterion (types I..IV)."""

    def __init__(self, models: dict):
        """``models``: ap_type (1..4) -> :class:`MsnnModel`."""
        self.models = dict(models)
        self._by_type = [self.models.get(t) for t in range(max(AP_TYPES) + 1)]

    @classmethod
    def load(cls, criterion: str = None, models_dir=None, scenario=None) -> 'MsnnSet':
        """Load ``msnn_{criterion}_type{1..4}.npz`` from ``models_dir`` (default: shipped).

        ``criterion`` None = the shipped default
        (:data:`~hlwnet_ros.learning.msnn_labels.DEFAULT_CRITERION`).

        Raises:
            ModelFileError: a file is missing, corrupt, of another kind or scenario, or
                holds another criterion, AP type or input set.
        """
        if criterion is None:
            from hlwnet_ros.learning.msnn_labels import DEFAULT_CRITERION
            criterion = DEFAULT_CRITERION
        folder = Path(models_dir) if models_dir is not None else MODELS_DIR
        models = {}
        for ap_type in AP_TYPES:
            path = folder / f'{model_name(criterion, ap_type)}.npz'
            model = MsnnModel.load(path, scenario)
            if model.criterion != criterion or model.ap_type != ap_type:
                raise ModelFileError(
                    f'model file {path} holds criterion {model.criterion!r} type '
                    f'{model.ap_type}, expected {criterion!r} type {ap_type}')
            if model.features != FEATURES:
                raise ModelFileError(f'model file {path} takes inputs {model.features}, '
                                     f'expected {FEATURES}')
            models[ap_type] = model
        return cls(models)

    def predict(self, ap_types: np.ndarray, features: np.ndarray) -> np.ndarray:
        """(N,) intervals in seconds: row i through the model of ``ap_types[i]``."""
        ap_types = np.asarray(ap_types, dtype=np.int64)
        features = np.asarray(features, dtype=np.float64)
        out = np.empty(len(ap_types))
        for ap_type in np.unique(ap_types):
            rows = ap_types == ap_type
            out[rows] = self._model(ap_type).predict(features[rows])
        return out

    def predict_one(self, ap_type: int, sinr_db: float, theta_rad: float,
                    speed_mps: float) -> float:
        """Update interval in seconds of one UE whose host is of ``ap_type``."""
        return self._model(ap_type).predict_one(sinr_db, theta_rad, speed_mps)

    def interval_s(self, ap_type: int, sinr_db: float, theta_rad: float,
                   speed_mps: float) -> float:
        """:meth:`predict_one` in plain Python floats (:meth:`MsnnModel.interval_s`)."""
        return self._model(ap_type).interval_s(sinr_db, theta_rad, speed_mps)

    def _model(self, ap_type) -> MsnnModel:
        model = self._by_type[ap_type] if 0 <= ap_type < len(self._by_type) else None
        if model is None:
            raise ValueError(f'no MSNN for AP type {ap_type}')
        return model


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


@numba.njit(cache=True, fastmath=True)
def _forward_batch(x, w1, b1, w2t, b2, w3, b3, scale, lo, hi, out):  # pragma: no cover
    n1, n2 = w2t.shape
    g = np.empty(n2)
    for k in range(x.shape[0]):
        _hidden(x[k], w1, b1, w2t, b2, g)
        z = b3
        for j in range(n2):
            if g[j] > 0.0:
                z += w3[j] * g[j]
        out[k] = min(max(scale / (1.0 + math.exp(-z)), lo), hi)
    return out


@numba.njit(cache=True, fastmath=True)
def _forward_one(x, w1, b1, w2t, b2, w3, b3, scale, lo, hi):  # pragma: no cover
    g = np.empty(w2t.shape[1])
    _hidden(x, w1, b1, w2t, b2, g)
    z = b3
    for j in range(g.shape[0]):
        if g[j] > 0.0:
            z += w3[j] * g[j]
    return min(max(scale / (1.0 + math.exp(-z)), lo), hi)


@numba.njit(cache=True, fastmath=True, inline='always')
def _hidden(x, w1, b1, w2t, b2, g):  # pragma: no cover
    # Layer 2 pre-activations, accumulated straight from each active layer-1 unit.
    n1, n2 = w2t.shape
    for j in range(n2):
        g[j] = b2[j]
    for i in range(n1):
        v = b1[i]
        for c in range(x.shape[0]):
            v += w1[i, c] * x[c]
        if v > 0.0:
            for j in range(n2):
                g[j] += w2t[i, j] * v
