"""The MSNN in torch (training only) and its export to folded numpy arrays (MODEL.md §8.1).

Layers: Linear(F, 16) [+ BatchNorm1d] + ReLU -> Linear(16, 4) [+ BatchNorm1d] + ReLU ->
Linear(4, 1) [+ BatchNorm1d] -> sigmoid, on min-max normalised inputs; the output times
2 s is the interval. BatchNorm after every linear layer is the authors' code; the paper has
none (``batchnorm=False``). At export the BatchNorm statistics (eval mode) and the input
normalisation are folded into the linear layers, so inference is three plain layers on raw
features (:mod:`hlwnet_ros.learning.msnn_inference`).
"""

import numpy as np
import torch
from torch import nn

#: Hidden widths N_L1, N_L2 (paper and code).
HIDDEN = (16, 4)


class MsnnTorch(nn.Module):
    """3-16-4-1 MSNN on normalised inputs; ``forward`` returns sigmoid outputs in (0, 1)."""

    def __init__(self, n_inputs: int = 3, batchnorm: bool = True):
        """Build the layers (``batchnorm`` as in the authors' code)."""
        super().__init__()
        widths = (n_inputs,) + HIDDEN + (1,)
        layers = []
        for i, (n_in, n_out) in enumerate(zip(widths, widths[1:])):
            layers.append(nn.Linear(n_in, n_out))
            if batchnorm:
                layers.append(nn.BatchNorm1d(n_out))
            if i < len(widths) - 2:
                layers.append(nn.ReLU())
        self.net = nn.Sequential(*layers)
        self.batchnorm = batchnorm

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N,) sigmoid outputs for (N, F) normalised inputs."""
        return torch.sigmoid(self.net(x)).squeeze(-1)

    def init_output_bias(self, mean_target: float) -> None:
        """Start the output at the mean target: bias = logit(mean) (faster, unbiased start).

        With BatchNorm on the output the BN shift plays the bias; it would otherwise start
        every sample at sigmoid(0) = 1 s and take many epochs to move.
        """
        p = min(max(mean_target, 1e-3), 1.0 - 1e-3)
        last = self.net[-1]
        with torch.no_grad():
            last.bias.fill_(float(np.log(p / (1.0 - p))))


def fold_arrays(model: MsnnTorch, input_min: np.ndarray, input_span: np.ndarray) -> dict:
    """Export ``model`` (eval statistics) as ``w1, b1, w2, b2, w3, b3`` on raw features.

    Args:
        model: a trained :class:`MsnnTorch`.
        input_min: (F,) value mapped to 0 by the input normalisation.
        input_span: (F,) max - min of the input normalisation (x_n = (x - min) / span).
    """
    linears = []
    pending = None
    for layer in model.net:
        if isinstance(layer, nn.Linear):
            pending = [layer.weight.detach().double().numpy().copy(),
                       layer.bias.detach().double().numpy().copy()]
            linears.append(pending)
        elif isinstance(layer, nn.BatchNorm1d):
            scale = (layer.weight.detach().double()
                     / torch.sqrt(layer.running_var.double() + layer.eps)).numpy()
            mean = layer.running_mean.detach().double().numpy()
            pending[0] = scale[:, None] * pending[0]
            pending[1] = scale * (pending[1] - mean) + layer.bias.detach().double().numpy()
    (w1, b1), (w2, b2), (w3, b3) = linears
    span = np.asarray(input_span, dtype=float)
    w1_raw = w1 / span[None, :]
    b1_raw = b1 - w1_raw @ np.asarray(input_min, dtype=float)
    return {'w1': w1_raw, 'b1': b1_raw, 'w2': w2, 'b2': b2, 'w3': w3, 'b3': b3}


class FoldedMsnnTorch(nn.Module):
    """Torch twin of an exported model (raw features in, seconds out), for parity/bench."""

    def __init__(self, arrays: dict, scale_s: float = 2.0, min_s: float = 0.01,
                 max_s: float = 2.0):
        """Build three linear layers from the folded arrays."""
        super().__init__()
        self.layers = nn.ModuleList()
        for w, b in (('w1', 'b1'), ('w2', 'b2'), ('w3', 'b3')):
            weight = torch.as_tensor(np.asarray(arrays[w]), dtype=torch.float32)
            lin = nn.Linear(weight.shape[1], weight.shape[0])
            with torch.no_grad():
                lin.weight.copy_(weight)
                lin.bias.copy_(torch.as_tensor(np.asarray(arrays[b]).reshape(-1)))
            self.layers.append(lin)
        self.scale_s, self.min_s, self.max_s = scale_s, min_s, max_s

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N,) intervals in seconds."""
        h = torch.relu(self.layers[0](x))
        h = torch.relu(self.layers[1](h))
        t = self.scale_s * torch.sigmoid(self.layers[2](h)).squeeze(-1)
        return torch.clamp(t, self.min_s, self.max_s)
