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


def have_torch(target: str) -> bool:
    """Whether torch imports; if not, say on stderr that ``target``'s torch rows are skipped.

    torch is a training dependency only (``requirements-train.txt``; ``make demo``'s venv has
    none): the rows that time the torch reference are skipped there, the rest still run.
    """
    try:
        import torch  # noqa: F401 - the import is the check
    except ImportError:
        import sys
        print(f'hlwnet bench {target}: torch is not installed, so the *-torch reference rows '
              'are skipped (`pip install -r requirements-train.txt` adds them)',
              file=sys.stderr)
        return False
    return True
