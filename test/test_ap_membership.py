"""The AP's pure core: admissions, releases, delayed commits and repeated requests."""

import math

import numpy as np
import pytest

from hlwnet_ros.network.ap_membership import INVALID, OK, UNKNOWN_UE, WRONG_AP, ApMembership


@pytest.mark.parametrize('ue, to_ap, rate, sinr, reason', [
    (0, 3, 10.0, 20.0, OK), (4, 3, 1e-3, -30.0, OK), (5, 3, 10.0, 20.0, UNKNOWN_UE),
    (-1, 3, 10.0, 20.0, UNKNOWN_UE), (0, 2, 10.0, 20.0, WRONG_AP),
    (0, 3, 0.0, 20.0, INVALID), (0, 3, math.nan, 20.0, INVALID),
    (0, 3, 10.0, math.inf, INVALID)])
def test_admission_problem_names_what_is_wrong(ue, to_ap, rate, sinr, reason):
    """The first problem found, in the srv's order (UE, AP, values)."""
    assert ApMembership(3, 5).admission_problem(ue, to_ap, rate, sinr) == reason


def test_admit_at_once_and_release():
    """Admitted UEs are members in ascending order; a release takes one out once."""
    ap = ApMembership(3, 10)
    for ue in (7, 2, 5):
        ap.admit(ue)
    assert ap.members().tolist() == [2, 5, 7] and ap.members().dtype == np.int32
    assert ap.n_attached == 3 and ap.admitted == 3
    assert ap.release(5, 3) and not ap.release(5, 3)  # not here any more
    assert not ap.release(2, 4)  # addressed to another AP: refused, UE stays
    assert ap.members().tolist() == [2, 7] and ap.released == 1


def test_a_delayed_admission_joins_the_allocation_at_its_commit():
    """Joining UEs count in replies but are members only from their commit on."""
    ap = ApMembership(0, 4)
    ap.admit(1, commit_at=12)
    ap.admit(3, commit_at=10)
    assert ap.n_attached == 2 and ap.members().tolist() == []
    assert ap.commit_due(9) == [] and ap.commit_due(10) == [3]
    assert ap.members().tolist() == [3]
    assert ap.commit_due(20) == [1] and ap.members().tolist() == [1, 3] and not ap.joining


def test_releasing_a_joining_ue_cancels_its_commit():
    """A UE handed on before its commit never joins."""
    ap = ApMembership(0, 4)
    ap.admit(2, commit_at=5)
    assert ap.serves(2) and ap.release(2, 0)
    assert ap.commit_due(100) == [] and ap.n_attached == 0


def test_a_repeated_request_gets_the_first_answer_a_new_one_does_not():
    """Per UE and service the newest handover's answer is kept."""
    ap = ApMembership(0, 4)
    first = object()
    assert ap.repeated('admit', 1, 77) is None
    assert ap.remember('admit', 1, 77, first) is first
    assert ap.repeated('admit', 1, 77) is first
    assert ap.repeated('admit', 1, 78) is None  # another handover
    assert ap.repeated('release', 1, 77) is None  # the other leg
    assert ap.repeated('admit', 2, 77) is None  # another UE
    ap.remember('admit', 1, 78, 'second')
    assert ap.repeated('admit', 1, 77) is None and ap.repeated('admit', 1, 78) == 'second'
