"""Mirror reflection of UE positions at the room walls."""

import numpy as np


def reflect_into_room(xy: np.ndarray, bounds: np.ndarray) -> tuple:
    """Fold positions back into the room [0, L] x [0, W] by reflecting at the walls.

    Any overshoot is handled, even one longer than the room (the path is unfolded as if
    the room were tiled with mirror images).

    Args:
        xy: (N, 2) positions, metres; may lie outside the room.
        bounds: (2,) room extent (L, W), metres.

    Returns:
        ``(folded, flipped)``: the (N, 2) positions inside the room and an (N, 2) bool
        array, True where an odd number of reflections happened on that axis (so the
        velocity component along that axis has changed sign).
    """
    tiles = np.floor(xy / bounds)
    tiles[xy == bounds] = 0.0  # on the far wall, not beyond it
    offset = xy - tiles * bounds  # exactly xy for positions inside the room
    flipped = (tiles.astype(np.int64) & 1).astype(bool)  # odd tile: mirrored
    folded = np.where(flipped, bounds - offset, offset)
    # Guards against one-ulp round-off in tiles * bounds for non-integer room sizes.
    return np.minimum(np.maximum(folded, 0.0), bounds), flipped


def any_outside(xy: np.ndarray, bounds: np.ndarray) -> bool:
    """Tell whether any position lies outside the room (cheap test before reflecting)."""
    return bool(xy.min() < 0.0 or (xy > bounds).any())
