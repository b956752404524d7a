"""Timing helpers shared by every ``hlwnet bench`` target."""

import statistics
import time


def measure(fn, *, repeats: int = 50, warmup: int = 3, min_time_s: float = 0.0) -> dict:
    """Time ``fn()`` and return ``{'median_us', 'min_us', 'max_us', 'repeats'}``.

    Args:
        fn: a zero-argument callable; its result is ignored.
        repeats: timed calls (at least this many).
        warmup: untimed calls first (JIT compilation, caches).
        min_time_s: keep timing until this much time has been spent, for tiny functions.
    """
    for _ in range(warmup):
        fn()
    samples = []
    start = time.perf_counter()
    while len(samples) < repeats or time.perf_counter() - start < min_time_s:
        t0 = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t0) * 1e6)
    return {'median_us': statistics.median(samples), 'min_us': min(samples),
            'max_us': max(samples), 'repeats': len(samples)}


def row(name: str, ues: int, timing: dict, **extra) -> dict:
    """One benchmark row: ``name``, ``ues``, the timing keys and any extras."""
    out = {'name': name, 'ues': ues}
    out.update(timing)
    out.update(extra)
    return out
