"""``speed``: MS-ATCNN against GT@Aver and SSS vs the average speed (paper Fig. 10).

Throughput vs v = 1..5 m/s, N_u = 50, for

* ``MS-ATCNN`` with its runtime (``--runtime-lag ji2024``: 2 ms + 164 us, one step);
* ``GT@Aver (Ideal)`` (no runtime), ``GT@Aver (Practical)`` (the authors' GT runtimes, e.g.
  0.451 s at 50 UEs) and ``GT@Aver (Practical, measured)`` (our own GT's runtime), all at
  the *Aver* interval: MS-ATCNN's measured mean interval at the same speed (``aver =
  'measured'``, the paper's "same amount of average update interval"), or Table III
  (``aver = 'paper'``, what the authors' scripts used);
* ``SSS``: SSS with the standard handover (time-to-trigger 160 ms, 1 dB margin).

With ``--handover-cost`` every handover interrupts the UE (200 ms horizontal, 500 ms
vertical): the cost of frequent handovers that the paper argues but does not simulate.
"""

from dataclasses import dataclass

from hlwnet_ros.experiments.outputs import (PlotSpec, document, evaluate_claim,
                                            series_from_results, skipped_from_results)
from hlwnet_ros.experiments.paper_numbers import AVER_S, CLAIMS, NOTES, PAPER
from hlwnet_ros.experiments.runner import (ExperimentConfig, Point, in_series_order,
                                           mean_intervals)

NAME = 'speed'
TITLE = "Network throughput versus the UEs' average speed (N_u = 50)"
PLOT = PlotSpec(TITLE, 'average speed (m/s)', 'network throughput (Mbps)')
SERIES = ('MS-ATCNN', 'GT@Aver (Ideal)', 'GT@Aver (Practical)',
          'GT@Aver (Practical, measured)', 'SSS')
#: GT@Aver variants: series -> runtime lag.
GT_LAGS = {'GT@Aver (Ideal)': 'ideal', 'GT@Aver (Practical)': 'ji2024',
           'GT@Aver (Practical, measured)': 'measured'}


@dataclass
class Config(ExperimentConfig):
    """The sweep of Fig. 10."""

    speeds: tuple = (1, 2, 3, 4, 5)
    """Average speeds v-bar, m/s."""
    ues: int = 50
    """Number of UEs."""
    aver: str = 'measured'
    """GT's interval: MS-ATCNN's measured mean (``measured``) or Table III (``paper``)."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized sweep (seconds)."""
        return cls(trials=2, speeds=(5,), duration_s=1.0)


def first_points(cfg: Config, xs, ues_of, speed_of) -> list:
    """MS-ATCNN and SSS at every x (``ues_of(x)`` UEs moving at ``speed_of(x)`` m/s)."""
    points = []
    for x in xs:
        common = dict(ues=ues_of(x), speed_mps=float(speed_of(x)), runtime_lag='ji2024')
        points.append(Point('MS-ATCNN', x, cfg.run_config('ms-atcnn', **common)))
        points.append(Point('SSS', x, cfg.run_config('sss-ttt', **common)))
    return points


def gt_points(cfg: Config, aver_s: dict, ues_of, speed_of) -> list:
    """GT@Aver ideal / practical / measured at every x with an Aver interval."""
    return [Point(series, x, cfg.run_config('gt', interval_s=interval, ues=ues_of(x),
                                            speed_mps=float(speed_of(x)), runtime_lag=lag))
            for x, interval in aver_s.items() for series, lag in GT_LAGS.items()]


def aver_intervals(cfg: Config, first, xs, speed_of) -> tuple:
    """``({x: Aver seconds}, source)``: measured from MS-ATCNN, else Table III."""
    step_s = cfg.load_scenario().step_s
    measured = mean_intervals(first, 'MS-ATCNN', step_s)
    if cfg.aver == 'measured' and measured:
        return measured, 'measured MS-ATCNN mean interval'
    table = {x: AVER_S[speed_of(x)] for x in xs if speed_of(x) in AVER_S}
    return table, 'Table III (the authors\' Aver values)'


def sweep(cfg: Config, runner, name: str, title: str, xs, ues_of, speed_of) -> dict:
    """Run MS-ATCNN, SSS and the GT@Aver variants over ``xs``; the experiment document."""
    first = runner.run(first_points(cfg, xs, ues_of, speed_of))
    aver_s, source = aver_intervals(cfg, first, xs, speed_of)
    results = in_series_order(first + runner.run(gt_points(cfg, aver_s, ues_of, speed_of)),
                              SERIES)
    series = series_from_results(results)
    claims = [evaluate_claim(c, series) for c in CLAIMS[name]]
    return document(name, title, cfg.to_dict(), series, PAPER[name], claims,
                    skipped=skipped_from_results(results),
                    aver_interval_s=aver_s, aver_source=source, paper_note=NOTES.get(name))


def run(cfg: Config, runner) -> dict:
    """Run the sweep over speeds and return the experiment document."""
    return sweep(cfg, runner, NAME, TITLE, cfg.speeds, lambda x: cfg.ues, lambda x: x)
