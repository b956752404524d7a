"""Process-level functions of the Cyclone DDS backend: the context, spinning, shutdown."""

import time

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware.cyclone_backend.context import Context

_context = None


def check_domain(domain_id):
    """Validate an explicit domain id (0..232)."""
    if domain_id is not None and not (isinstance(domain_id, int) and 0 <= domain_id <= 232):
        raise ConfigError(f'domain_id must be an integer in [0, 232]; got {domain_id!r}')
    return domain_id


def init(domain_id=None) -> Context:
    """Create the process context now (nodes create it on demand otherwise)."""
    return get_context(domain_id)


def get_context(domain_id=None) -> Context:
    """The live process context, created on first use (one participant per process)."""
    global _context
    check_domain(domain_id)
    if _context is None or not _context.ok:
        _context = Context(domain_id)
    elif domain_id is not None and domain_id != _context.domain_id:
        raise ConfigError(f'this process already uses DDS domain {_context.domain_id}; all '
                          f'nodes of one process share it (asked for {domain_id})')
    return _context


def ok() -> bool:
    """Whether the context is up (False after :func:`shutdown`)."""
    return _context is not None and _context.ok


def spin_once(node=None, timeout_sec=None) -> bool:
    """Run the callbacks that are ready, waiting up to ``timeout_sec``.

    All nodes of the process share one loop, so ``node`` only selects the context.
    """
    ctx = node.context if node is not None else _context
    return ctx.spin_once(timeout_sec) if ctx is not None else False


def spin(node=None) -> None:
    """Spin until :func:`shutdown` (Ctrl-C raises ``KeyboardInterrupt`` out of here)."""
    ctx = node.context if node is not None else _context
    if ctx is not None:
        ctx.spin()


def spin_until_future_complete(node, future, timeout_sec=None) -> bool:
    """Spin until ``future`` is done or ``timeout_sec`` passes; return ``future.done()``."""
    deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
    while not future.done() and node.context.ok:
        left = None if deadline is None else deadline - time.monotonic()
        if left is not None and left <= 0:
            break
        node.context.spin_once(0.05 if left is None else min(left, 0.05))
    return future.done()


def shutdown() -> None:
    """Delete the participant; peers see every node of this process leave."""
    if _context is not None:
        _context.shutdown()
