"""A Cyclone DDS WaitSet that reports *which* conditions fired.

cyclonedds-python's ``WaitSet.wait`` only returns how many entities triggered, so a loop
would have to poll every reader. Here each attached condition carries a small integer, and
``dds_waitset_wait`` fills an array with the integers of the triggered ones.
"""

import ctypes as ct

from cyclonedds.core import DDS, DDSException

_dll = DDS._dll_handle
_dll.dds_create_waitset.restype = ct.c_int32
_dll.dds_create_waitset.argtypes = [ct.c_int32]
_dll.dds_waitset_attach.restype = ct.c_int32
_dll.dds_waitset_attach.argtypes = [ct.c_int32, ct.c_int32, ct.c_ssize_t]
_dll.dds_waitset_detach.restype = ct.c_int32
_dll.dds_waitset_detach.argtypes = [ct.c_int32, ct.c_int32]
_dll.dds_waitset_wait.restype = ct.c_int32
_dll.dds_waitset_wait.argtypes = [ct.c_int32, ct.POINTER(ct.c_ssize_t), ct.c_size_t, ct.c_int64]
_dll.dds_delete.restype = ct.c_int32
_dll.dds_delete.argtypes = [ct.c_int32]

INFINITE_NS = 0x7FFFFFFFFFFFFFFF


class IndexedWaitSet:
    """WaitSet over conditions identified by integer keys."""

    def __init__(self, participant):
        self._ref = _dll.dds_create_waitset(participant._ref)
        if self._ref < 0:
            raise DDSException(self._ref, 'creating a waitset')
        self._attached = {}
        self._buffer = (ct.c_ssize_t * 64)()

    def attach(self, condition, key: int) -> None:
        """Wake :meth:`wait` with ``key`` when ``condition`` triggers (keeps a reference)."""
        ret = _dll.dds_waitset_attach(self._ref, condition._ref, key)
        if ret < 0:
            raise DDSException(ret, 'attaching a condition to the waitset')
        self._attached[key] = condition
        if len(self._attached) > len(self._buffer):
            self._buffer = (ct.c_ssize_t * (2 * len(self._attached)))()

    def detach(self, key: int) -> None:
        """Stop watching the condition attached under ``key``."""
        condition = self._attached.pop(key, None)
        if condition is not None:
            _dll.dds_waitset_detach(self._ref, condition._ref)

    def wait(self, timeout_ns: int):
        """Block up to ``timeout_ns``; return the keys of the triggered conditions."""
        timeout_ns = max(0, min(int(timeout_ns), INFINITE_NS))
        n = _dll.dds_waitset_wait(self._ref, self._buffer, len(self._buffer), timeout_ns)
        if n < 0:
            raise DDSException(n, 'waiting on the waitset')
        return [self._buffer[i] for i in range(min(n, len(self._buffer)))]

    def close(self) -> None:
        """Delete the waitset."""
        if self._ref > 0:
            _dll.dds_delete(self._ref)
            self._ref = 0
            self._attached.clear()
