"""Run a block of small numpy products on one BLAS thread, cheaply (a few microseconds).

A vector-matrix product the size of ATCNN's first layer (``900 x 512`` float32 at 50 UEs)
takes about 36 us on one OpenBLAS thread; with two threads on a busy two-core host it took
60-215 us, the threads waiting for each other. ``threadpoolctl``'s ``limit`` context costs
about 15 us per use, so :class:`OneBlasThread` keeps the BLAS controllers of the process
(found once) and sets their thread count directly, restoring it on exit. The split over
threads does not change OpenBLAS's gemv results (each output is one thread's dot product).
"""

#: The process's BLAS controllers (threadpoolctl), found on first use; after numpy loads.
_CONTROLLERS = None


def _blas_controllers() -> list:
    global _CONTROLLERS
    if _CONTROLLERS is None:
        import numpy  # noqa: F401  (loads the BLAS that threadpoolctl should find)
        from threadpoolctl import ThreadpoolController
        _CONTROLLERS = [c for c in ThreadpoolController().lib_controllers
                        if c.user_api == 'blas']
    return _CONTROLLERS


class OneBlasThread:
    """Context manager: the process's BLAS (those loaded at first use) on one thread inside."""

    def __init__(self):
        self._libs = _blas_controllers()
        self._restore = []  # one list per open block (nested blocks restore nothing)

    def __enter__(self):
        restore = []
        for lib in self._libs:
            n = lib.get_num_threads()
            if n != 1:
                lib.set_num_threads(1)
                restore.append((lib, n))
        self._restore.append(restore)
        return self

    def __exit__(self, *exc):
        for lib, n in self._restore.pop():
            lib.set_num_threads(n)
        return False
