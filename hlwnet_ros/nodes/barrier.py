"""The lockstep barrier: what every node must report in one phase of a step, and who did.

Keys name one expected report, e.g. ``('done', 'ue_3')`` (UE 3's StepDone),
``('feedback', 'ue_3')``, ``('ap_state', 'ap_5')``; the second element is the node that
owes it. A phase is complete when every expected key of every live node has arrived; if
it is not complete ``timeout_s`` after it opened, the nodes owing the missing reports are
declared lost and later phases expect nothing from them. Reports of another step, of an
unexpected key or a repeated one are ignored (counted as ``stray``).
"""

import time


class PhaseBarrier:
    """One phase at a time: ``open(step, keys)``, ``arrive(step, key, payload)``, ``complete``.

    Args:
        timeout_s: seconds a phase may stay incomplete before its late nodes are lost.
    """

    def __init__(self, timeout_s: float):
        self.timeout_s = timeout_s
        self.step = None
        self.lost = {}
        """Node name -> the step at which it was declared lost."""
        self.stray = 0
        """Reports ignored: wrong step, unexpected or repeated."""
        self._expected = set()
        self._payloads = {}
        self._opened = 0.0

    def open(self, step: int, keys) -> None:
        """Start the phase of ``step`` expecting ``keys`` (those of lost nodes are dropped)."""
        self.step = step
        self._expected = {k for k in keys if k[1] not in self.lost}
        self._payloads = {}
        self._opened = time.monotonic()

    def arrive(self, step: int, key, payload=None) -> bool:
        """Record a report; returns whether it counted."""
        if step != self.step or key not in self._expected or key in self._payloads:
            self.stray += 1
            return False
        self._payloads[key] = payload
        return True

    @property
    def complete(self) -> bool:
        """Every expected report of the open phase has arrived."""
        return self.step is not None and self._expected <= self._payloads.keys()

    def missing(self) -> list:
        """Expected keys not yet reported, sorted."""
        return sorted(self._expected - self._payloads.keys())

    def payloads(self, kind: str) -> dict:
        """``{node: payload}`` of the reports of ``kind`` in the open phase."""
        return {node: p for (k, node), p in self._payloads.items() if k == kind}

    def expired(self) -> bool:
        """The open phase has waited longer than ``timeout_s``."""
        return not self.complete and time.monotonic() - self._opened > self.timeout_s

    def declare_missing_lost(self) -> list:
        """Mark the nodes owing missing reports lost; returns their names, sorted."""
        nodes = sorted({node for _, node in self.missing()})
        for node in nodes:
            self.lost.setdefault(node, self.step)
        self._expected = {k for k in self._expected if k[1] not in self.lost}
        return nodes

    def is_lost(self, node: str) -> bool:
        """Whether ``node`` has been declared lost."""
        return node in self.lost

    def waited_s(self) -> float:
        """Seconds since the open phase started."""
        return time.monotonic() - self._opened
