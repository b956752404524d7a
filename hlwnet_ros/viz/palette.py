"""One identity colour per access point, the same in every marker frame and every plot.

Matplotlib's ``tab20`` without its two greys (grey means "no host" or "lost"), in tab20's
order; APs beyond 18 wrap around. Plain tuples, so a node process draws without importing
matplotlib.
"""

_HEX = ('1f77b4', 'aec7e8', 'ff7f0e', 'ffbb78', '2ca02c', '98df8a', 'd62728', 'ff9896',
        '9467bd', 'c5b0d5', '8c564b', 'c49c94', 'e377c2', 'f7b6d2', 'bcbd22', 'dbdb8d',
        '17becf', '9edae5')

PALETTE = tuple(tuple(int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4)) for h in _HEX)
"""RGB in [0, 1] of each palette entry."""

NO_HOST_RGB = (0.5, 0.5, 0.5)
"""A UE without a host AP (outage), or whose agent was declared lost."""


def ap_rgb(ap: int) -> tuple:
    """RGB in [0, 1] of AP ``ap`` (0-based)."""
    if ap < 0:
        raise ValueError(f'AP index must be >= 0, got {ap}')
    return PALETTE[ap % len(PALETTE)]


def ap_rgba(n_aps: int, alpha: float = 1.0) -> list:
    """``[(r, g, b, alpha), ...]`` of APs ``0 .. n_aps - 1``."""
    return [ap_rgb(a) + (alpha,) for a in range(n_aps)]
