"""Which UEs one access point serves: admissions, releases and delayed commits.

The pure core of the ``access_point`` node (:mod:`hlwnet_ros.nodes.access_point`): the node
turns a service request into a call here and the answer back into a response, so this
holds no middleware object and is unit-tested on its own (``test/test_ap_membership.py``).

A handover admits a UE at its new AP (first leg) and releases it at the old one (last
leg). With an emulated backhaul delay the admitted UE joins only at its commit: a lockstep
step, or a wall-clock time in ns in realtime (both are plain integers here, compared with
the ``now`` given to :meth:`ApMembership.commit_due`). There is no admission limit, as in
the engine (MODEL.md: every UE goes to the AP its policy picks).

A UE whose reply was lost asks again with the same handover id
(:mod:`hlwnet_ros.nodes.calls`); it gets the answer it was given the first time, so a
repeated request neither counts a second admission nor fails a release already done.
"""

import math

import numpy as np

OK, UNKNOWN_UE, WRONG_AP, INVALID = 'ok', 'unknown_ue', 'wrong_ap', 'invalid'
"""Why an admission is refused (the srv's ``REASON_*``; :data:`OK`: admitted)."""


class ApMembership:
    """The attached and joining UEs of AP ``ap_id`` in a network of ``n_ues`` UEs.

    Args:
        ap_id: this AP's index.
        n_ues: UEs in the network (a request about another index is refused).
    """

    def __init__(self, ap_id: int, n_ues: int):
        self.ap_id, self.n_ues = ap_id, n_ues
        self.attached = set()
        """UEs in this AP's allocation."""
        self.joining = {}
        """UE -> its commit (lockstep step or realtime wall ns) while a delay runs."""
        self.admitted = 0
        """Admissions granted (repeats not counted)."""
        self.released = 0
        """Releases done (repeats not counted)."""
        self._answered = {}

    def admission_problem(self, ue: int, to_ap: int, rate_mbps: float,
                          sinr_db: float) -> str:
        """:data:`OK`, or why a request to admit ``ue`` is refused."""
        if not 0 <= ue < self.n_ues:
            return UNKNOWN_UE
        if to_ap != self.ap_id:
            return WRONG_AP
        if not (math.isfinite(rate_mbps) and rate_mbps > 0 and math.isfinite(sinr_db)):
            return INVALID
        return OK

    def admit(self, ue: int, commit_at=None) -> None:
        """Attach ``ue`` now, or from ``commit_at`` (see :meth:`commit_due`)."""
        self.admitted += 1
        if commit_at is None:
            self.attached.add(ue)
        else:
            self.joining[ue] = commit_at

    def release(self, ue: int, ap_id: int) -> bool:
        """Let ``ue`` go; whether it was here (and the request was for this AP)."""
        if ap_id != self.ap_id or not self.serves(ue):
            return False
        self.attached.discard(ue)
        self.joining.pop(ue, None)
        self.released += 1
        return True

    def serves(self, ue: int) -> bool:
        """Whether ``ue`` is attached or joining."""
        return ue in self.attached or ue in self.joining

    def commit_due(self, now: int) -> list:
        """Attach the joining UEs whose commit is at or before ``now``; those UEs."""
        due = sorted(u for u, at in self.joining.items() if at <= now)
        for ue in due:
            del self.joining[ue]
            self.attached.add(ue)
        return due

    @property
    def n_attached(self) -> int:
        """Attached and joining UEs (what a reply reports)."""
        return len(self.attached) + len(self.joining)

    def members(self) -> np.ndarray:
        """The attached UEs in ascending order (int32, as ``ApState.attached_ues``)."""
        return np.array(sorted(self.attached), dtype=np.int32)

    def repeated(self, service: str, ue: int, handover_id: int):
        """The answer already given to this handover's ``service`` request, or ``None``."""
        given_id, answer = self._answered.get((service, ue), (None, None))
        return answer if given_id == handover_id else None

    def remember(self, service: str, ue: int, handover_id: int, answer):
        """Keep ``answer`` (the UE's newest handover per service); return it."""
        self._answered[(service, ue)] = (handover_id, answer)
        return answer
