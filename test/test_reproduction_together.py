"""REPRODUCTION.md's Table III / Fig. 5 / Fig. 9 section: c, the gates and the ceiling."""

import pytest

from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments import reproduction_together as together
from hlwnet_ros.experiments.outputs import claim_row


def test_closeness_is_the_issue_s_c():
    exact = list(paper.TABLE_III_MS)
    assert together.closeness(exact, 5.0) == pytest.approx(1.0)
    assert together.closeness(exact, 2.5) == pytest.approx(0.0 + 0.5)
    off = [t * 1.5 for t in exact]  # 50 % off: 2 x the 25 % tolerance
    assert together.closeness(off, 1.0) == pytest.approx(2.0)
    assert together.closeness(exact[:4] + [None], 1.0) is None
    assert together.closeness(exact, None) is None


def _docs(intervals_ms, gaps, fig9):
    series = {'MS-ATCNN': {'x': list(paper.SPEEDS), 'y': intervals_ms,
                           'ci95': [0.0] * 5}}
    runs = [{'speed_mps': float(v), 'gap_pct': g} for v, g in zip(paper.SPEEDS, gaps)]
    rank = [{'criterion': 'ji2024', 'degradation': 0.1, 'cap_s': 2.0, 'mean_gap_pct': 6.5,
             'worst_interval_deviation': 0.36, 'c': 1.43,
             'interval_ms': {f'{v:g}': 700.0 for v in paper.SPEEDS}},
            {'criterion': 'ji2024', 'degradation': 0.1, 'cap_s': None, 'mean_gap_pct': 17.0,
             'worst_interval_deviation': 0.2, 'c': 3.4,
             'interval_ms': {f'{v:g}': 900.0 for v in paper.SPEEDS}}]
    ceiling = {f'{v:g}': {'table_iii_ms': t, 'best': 2.0 + v, 'frontier': 3.0 + v}
               for v, t in zip(paper.SPEEDS, paper.TABLE_III_MS)}
    return {'intervals': {'series': series},
            'gap-cdf': {'gap_stats': {'mean_pct': sum(gaps) / 5}, 'runs': runs},
            'update-schemes': {'claims': [claim_row('MS-ATCNN / ATCNN@Aver at 5 m/s', 1.1,
                                                    fig9, ('>=', 1.05))]},
            'gap-decomposition': {'ranking': rank, 'ceiling': ceiling}}


def test_section_reports_each_gate_with_the_oracle_beside_it():
    docs = _docs([t * 1.1 for t in paper.TABLE_III_MS], [2.0, 4.0, 6.0, 8.0, 10.0], 1.02)
    text = '\n'.join(together.section(docs))
    assert together.TITLE in text
    assert 'Table III (`intervals`, within 25 % at every v and decreasing): pass' in text
    assert 'Fig. 5 (`gap-cdf`, mean gap <= 5 %): **no**; 6.00 %' in text
    assert 'the oracle of the same labels: 6.50 %' in text
    assert 'Fig. 9' in text and '**no**; 1.020' in text
    assert "the oracle's best c = 1.43" in text  # no candidate reaches c <= 1
    # the shipped row: c = max(0.1 / 0.25, 6 / 5) = 1.2
    assert '| 0.10 | 6.00 | 1.020 | 1.20 |' in text
    # ceiling, frontier at Table III's interval; none read at 75 % (no curves); measured
    assert '| 5 | 443 | 7.0 | 8.0 | - | 10.0 |' in text


def test_section_says_what_is_not_measured():
    text = '\n'.join(together.section({}))
    assert 'not measured' in text and 'no `gap-decomposition.json`' in text
