"""The RNN interval model in torch (training only) and its export (MODEL.md §8.4).

The authors' ``ATCNN_model.RNN``: ``nn.RNN(3, 32, num_layers=3, dropout=0.5, tanh,
batch_first)`` over the 10-step window, ``Linear(32, 1)`` on the last step's top hidden
state, sigmoid; the interval is 2 s times the output. Inputs are min-max normalised; the
export folds the normalisation into the first layer's input weights, so
:mod:`hlwnet_ros.learning.rnn_inference` runs on raw features.
"""

import numpy as np
import torch
from torch import nn

#: Hidden width, layers and dropout of the authors' RNN.
HIDDEN, LAYERS, DROPOUT = 32, 3, 0.5


class RnnTorch(nn.Module):
    """3-layer tanh RNN + linear + sigmoid; ``forward`` returns outputs in (0, 1)."""

    def __init__(self, n_inputs: int = 3, hidden: int = HIDDEN, layers: int = LAYERS,
                 dropout: float = DROPOUT):
        """Build the layers (the authors' sizes by default)."""
        super().__init__()
        self.rnn = nn.RNN(n_inputs, hidden, num_layers=layers, nonlinearity='tanh',
                          dropout=dropout, batch_first=True)
        self.fc = nn.Linear(hidden, 1)

    def forward(self, x: torch.Tensor, h0: torch.Tensor = None) -> tuple:
        """``(outputs (B,), h (L, B, H))`` for normalised windows (B, W, F)."""
        seq, h = self.rnn(x, h0)
        return torch.sigmoid(self.fc(seq[:, -1])).squeeze(-1), h

    def init_output_bias(self, mean_target: float) -> None:
        """Start the output at the mean target (bias = logit(mean))."""
        p = min(max(mean_target, 1e-3), 1.0 - 1e-3)
        with torch.no_grad():
            self.fc.bias.fill_(float(np.log(p / (1.0 - p))))


def export_arrays(model: RnnTorch, input_min: np.ndarray, input_span: np.ndarray) -> dict:
    """``w_ih{l}, w_hh{l}, b{l}`` per layer and ``w_out, b_out``, on raw features.

    Layer 0's input weights absorb ``x_n = (x - min) / span``; the two biases of each layer
    are summed (they only ever appear added).
    """
    span = np.asarray(input_span, dtype=float)
    lo = np.asarray(input_min, dtype=float)
    out = {}
    for layer in range(model.rnn.num_layers):
        w_ih = getattr(model.rnn, f'weight_ih_l{layer}').detach().double().numpy()
        w_hh = getattr(model.rnn, f'weight_hh_l{layer}').detach().double().numpy()
        b = (getattr(model.rnn, f'bias_ih_l{layer}') + getattr(model.rnn, f'bias_hh_l{layer}'))
        b = b.detach().double().numpy()
        if layer == 0:
            w_ih = w_ih / span[None, :]
            b = b - w_ih @ lo
        out[f'w_ih{layer}'], out[f'w_hh{layer}'], out[f'b{layer}'] = w_ih, w_hh, b
    out['w_out'] = model.fc.weight.detach().double().numpy()
    out['b_out'] = model.fc.bias.detach().double().numpy()
    return out
