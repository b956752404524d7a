"""``update-schemes``: MS-ATCNN against ATCNN with other update schemes (paper Fig. 9).

Throughput vs the average speed v = 1..5 m/s, N_u = 50, runtime not modelled (ideal lag),
for MS-ATCNN, ATCNN at fixed intervals of 10 / 200 / 1000 / 2000 ms, ATCNN@Aver (fixed at
MS-ATCNN's measured mean interval at the same speed, so both spend the same feedback) and
ATCNN@LR (the paper's linear speed-to-interval rule). Every method sees the same traces
(trial k has seed k for all of them).
"""

from dataclasses import dataclass

from hlwnet_ros.experiments.outputs import (PlotSpec, document, evaluate_claim,
                                            series_from_results, skipped_from_results)
from hlwnet_ros.experiments.paper_numbers import CLAIMS, NOTES, PAPER
from hlwnet_ros.experiments.runner import (ExperimentConfig, Point, in_series_order,
                                           mean_intervals)

NAME = 'update-schemes'
TITLE = 'Throughput of MS-ATCNN and ATCNN with different update schemes (N_u = 50)'
PLOT = PlotSpec(TITLE, 'average speed (m/s)', 'network throughput (Mbps)')
#: Fixed ATCNN update intervals, seconds.
FIXED_INTERVALS_S = (0.01, 0.2, 1.0, 2.0)
SERIES = ('MS-ATCNN', 'ATCNN@10ms', 'ATCNN@200ms', 'ATCNN@1000ms', 'ATCNN@2000ms',
          'ATCNN@Aver', 'ATCNN@LR')


@dataclass
class Config(ExperimentConfig):
    """The sweep of Fig. 9."""

    speeds: tuple = (1, 2, 3, 4, 5)
    """Average speeds v-bar, m/s."""
    ues: int = 50
    """Number of UEs."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized sweep (seconds)."""
        return cls(trials=2, speeds=(5,), duration_s=1.0)


def first_points(cfg: Config) -> list:
    """MS-ATCNN, the fixed-interval ATCNNs and ATCNN@LR at every speed."""
    points = []
    for v in cfg.speeds:
        common = dict(ues=cfg.ues, speed_mps=float(v))
        points.append(Point('MS-ATCNN', v, cfg.run_config('ms-atcnn', **common)))
        for interval in FIXED_INTERVALS_S:
            points.append(Point(f'ATCNN@{round(interval * 1000)}ms', v,
                                cfg.run_config('atcnn', interval_s=interval, **common)))
        points.append(Point('ATCNN@LR', v, cfg.run_config('atcnn-lr', **common)))
    return points


def aver_points(cfg: Config, aver_s: dict) -> list:
    """ATCNN@Aver at every speed where MS-ATCNN's mean interval is known."""
    return [Point('ATCNN@Aver', v, cfg.run_config('atcnn', interval_s=aver_s[v], ues=cfg.ues,
                                                  speed_mps=float(v)))
            for v in cfg.speeds if v in aver_s]


def run(cfg: Config, runner) -> dict:
    """Run the sweep and return the experiment document."""
    first = runner.run(first_points(cfg))
    step_s = cfg.load_scenario().step_s
    aver_s = mean_intervals(first, 'MS-ATCNN', step_s)
    results = in_series_order(first + runner.run(aver_points(cfg, aver_s)), SERIES)
    series = series_from_results(results)
    claims = [evaluate_claim(c, series) for c in CLAIMS[NAME]]
    skipped = skipped_from_results(results)
    if not aver_s:
        skipped['ATCNN@Aver'] = 'needs the MS-ATCNN mean interval, and MS-ATCNN did not run'
    return document(NAME, TITLE, cfg.to_dict(), series, PAPER[NAME], claims, skipped=skipped,
                    aver_interval_s=aver_s, paper_note=NOTES[NAME])
