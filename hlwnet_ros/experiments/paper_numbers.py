"""The numbers the paper states (MODEL.md §11, Table III), and the claims built on them.

:data:`PAPER` maps an experiment to the points the paper's text gives for its series, in
the experiments' units (Mbps, ms, us, s^2); ``None`` where the paper states nothing. The
paper publishes no figure data, so a curve is known only where the text quotes a number.
Values marked *derived* in :data:`NOTES` are computed from a stated percentage (e.g. SSS at
5 m/s from "322.5 % lower than MS-ATCNN's 1,690 Mbps").

:data:`CLAIMS` lists, per experiment, the paper's statements as :class:`Claim` objects: a
ratio (or value) of our series at given x against the paper's, with the issue's pass gate
where it sets one.
"""

from dataclasses import dataclass
from typing import Optional

SPEEDS = [1, 2, 3, 4, 5]
#: Table III: MS-ATCNN's average update interval at v-bar = 1..5 m/s, ms.
TABLE_III_MS = [1014, 742, 626, 490, 443]
#: The authors' finer 'Aver' list (get_Average_UTI.py), m/s -> s (MODEL.md §8.4).
AVER_S = {1: 1.014, 1.5: 0.8273, 2: 0.7415, 2.5: 0.6384, 3: 0.6263, 4: 0.4896, 5: 0.4427}


def _at(xs, pairs) -> dict:
    """``{'x': xs, 'y': [...]}`` with the values of ``pairs`` (x -> y) and None elsewhere."""
    return {'x': list(xs), 'y': [pairs.get(x) for x in xs]}


PAPER = {
    'update-schemes': {
        'MS-ATCNN': _at(SPEEDS, {5: 1740}),
        'ATCNN@Aver': _at(SPEEDS, {5: 1580}),
        'ATCNN@LR': _at(SPEEDS, {5: round(1740 / 1.392)}),
    },
    'speed': {
        'MS-ATCNN': _at(SPEEDS, {1: 1750, 5: 1690}),
        'GT@Aver (Practical)': _at(SPEEDS, {1: 1700, 5: 1100}),
        'SSS': _at(SPEEDS, {5: round(1690 / 4.225)}),
    },
    'ues': {},
    'gap-cdf': {},
    'intervals': {
        'MS-ATCNN': _at(SPEEDS, dict(zip(SPEEDS, TABLE_III_MS))),
        'MS-ATCNN (paper labels)': _at(SPEEDS, dict(zip(SPEEDS, TABLE_III_MS))),
    },
    'robustness': {},
    'runtime': {
        'ATCNN': {'x': [10, 100], 'y': [120.0, 184.0]},
        'MSNN': {'x': [10, 100], 'y': [2.0, 2.0]},
        'GT': {'x': [10, 100], 'y': [10000.0, 700000.0]},
    },
    'ablation': {
        'MSNN': {'x': [0], 'y': [0.200]},
        'MSNN w/o SINR': {'x': [0], 'y': [0.226]},
        'MSNN w/o direction': {'x': [0], 'y': [0.236]},
        'MSNN w/o speed': {'x': [0], 'y': [0.381]},
    },
}

NOTES = {
    'update-schemes': 'ATCNN@LR at 5 m/s is derived from "39.2 % gap" to MS-ATCNN; the 5 m/s '
                      'MS-ATCNN value of Fig. 9 (1,740 Mbps) differs from Fig. 10 (1,690).',
    'speed': 'SSS at 5 m/s is derived from "MS-ATCNN 322.5 % higher" (1,690 / 4.225).',
    'intervals': "Table III; the authors' number is the mean MSNN output at t = 0 over 2000 "
                 'random draws (get_Average_UTI.py), ours the mean of the intervals MSNN '
                 'produced in the runs. The authors trained their MSNNs on the ji2024 '
                 '(instantaneous) labels, so the table applies to both of our series.',
    'runtime': 'Paper Fig. 13 (MATLAB R2022b on an i5-10500): only the end points are quoted.',
    'ablation': 'Paper Fig. 8: error variance (s^2) of the MSNN with one input removed, all '
                'AP types pooled (x = 0); 80 % CIs [-406, 576], [-412, 697], [-479, 730], '
                '[-417, 1252] ms.',
}


@dataclass(frozen=True)
class Claim:
    """One statement of the paper, checked against our series.

    ``ours`` = y(num) / y(den) (or y(num) without ``den``) at x; with ``x = None`` the
    ratio is taken at every x both series share and reduced by ``reduce`` (``min`` or
    ``max``).
    """

    label: str
    paper: Optional[float]
    num: str
    x: Optional[float] = None
    den: Optional[str] = None
    reduce: str = 'min'
    gate: Optional[tuple] = None
    """``('>=', 1.05)`` or ``('<=', 5.0)``: the issue's pass condition on ``ours``."""


CLAIMS = {
    'update-schemes': [
        Claim('MS-ATCNN / ATCNN@Aver at 5 m/s', 1.101, 'MS-ATCNN', 5, 'ATCNN@Aver',
              gate=('>=', 1.05)),
        Claim('MS-ATCNN / ATCNN@LR at 1 m/s', 1.080, 'MS-ATCNN', 1, 'ATCNN@LR'),
        Claim('MS-ATCNN / ATCNN@LR at 5 m/s', 1.392, 'MS-ATCNN', 5, 'ATCNN@LR'),
        Claim('MS-ATCNN / ATCNN@200ms at 5 m/s ("comparable")', 1.0, 'MS-ATCNN', 5,
              'ATCNN@200ms'),
        Claim('ATCNN@10ms / MS-ATCNN, lowest over v ("highest of all")', None, 'ATCNN@10ms',
              None, 'MS-ATCNN', gate=('>=', 1.0)),
        Claim('MS-ATCNN at 5 m/s (Mbps)', 1740, 'MS-ATCNN', 5),
    ],
    'speed': [
        Claim('MS-ATCNN / SSS at 5 m/s', 4.225, 'MS-ATCNN', 5, 'SSS', gate=('>=', 3.0)),
        Claim('MS-ATCNN / GT@Aver (Practical) at 5 m/s', 1.591, 'MS-ATCNN', 5,
              'GT@Aver (Practical)', gate=('>=', 1.3)),
        Claim('MS-ATCNN / GT@Aver (Practical) at 1 m/s', 1.029, 'MS-ATCNN', 1,
              'GT@Aver (Practical)'),
        Claim('MS-ATCNN / GT@Aver (Ideal) at 5 m/s ("comparable")', 1.0, 'MS-ATCNN', 5,
              'GT@Aver (Ideal)'),
        Claim('MS-ATCNN at 1 m/s (Mbps)', 1750, 'MS-ATCNN', 1),
        Claim('MS-ATCNN at 5 m/s (Mbps)', 1690, 'MS-ATCNN', 5),
    ],
    'ues': [
        Claim('MS-ATCNN / GT@Aver (Practical) at 100 UEs', 3.15, 'MS-ATCNN', 100,
              'GT@Aver (Practical)', gate=('>=', 2.0)),
        Claim('MS-ATCNN / GT@Aver (Practical) at 30 UEs ("almost the same")', 1.0,
              'MS-ATCNN', 30, 'GT@Aver (Practical)'),
        Claim('GT@Aver (Practical) / (Ideal) at 100 UEs (gap 62.2 %)', 0.378,
              'GT@Aver (Practical)', 100, 'GT@Aver (Ideal)'),
        Claim('GT@Aver (Practical) / (Ideal) at 10 UEs (gap 0 %)', 1.0,
              'GT@Aver (Practical)', 10, 'GT@Aver (Ideal)'),
        Claim('MS-ATCNN / GT@Aver (Ideal) at 100 UEs (MS-ATCNN above)', None, 'MS-ATCNN', 100,
              'GT@Aver (Ideal)'),
    ],
    'gap-cdf': [],
    'intervals': [],
    'robustness': [
        Claim('MS-ATCNN@Gauss-Markov / @RWP, lowest over N_u ("< 5 % lower")', 0.95,
              'MS-ATCNN@Gauss-Markov', None, 'MS-ATCNN@RWP'),
        Claim('MS-ATCNN@RandomWalk / @RWP, lowest over N_u ("within 12 %")', 0.88,
              'MS-ATCNN@RandomWalk', None, 'MS-ATCNN@RWP'),
        Claim('RNN-ATCNN@RWP / MS-ATCNN@RWP, lowest over N_u ("up to 20 % lower")', 0.80,
              'RNN-ATCNN@RWP', None, 'MS-ATCNN@RWP'),
    ],
    'runtime': [
        Claim('GT at 100 UEs (us)', 700000.0, 'GT', 100),
        Claim('ATCNN at 100 UEs (us)', 184.0, 'ATCNN', 100),
        Claim('MSNN at 100 UEs (us)', 2.0, 'MSNN', 100),
    ],
    'ablation': [],
}

#: Scalar facts for experiments whose claims are not series ratios.
GAP_MEAN_PCT = 2.0
GAP_NEGATIVE_FRACTION = 0.10
GAP_MEAN_GATE = ('<=', 5.0)
INTERVAL_TOLERANCE = 0.25
#: GT runtime over MS-ATCNN's (ATCNN + MSNN) at 10 and 100 UEs (paper Fig. 13).
GT_OVER_MS_ATCNN = {10: 80.0, 100: 3800.0}
