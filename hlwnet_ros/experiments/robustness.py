"""``robustness``: MS-ATCNN trained on RWP, tested on other mobility (paper Fig. 12b).

Throughput vs N_u = 20, 40, ..., 100 at v = 2 m/s, 5 s runs (the authors' script
UTI_Throughput_RNN_MSNN_figure.py), no runtime: MS-ATCNN (its MSNNs trained on random
waypoint labels) under random waypoint, Gauss-Markov (alpha 0.8, sigma 1 m/s) and random
walk (20 m flights), and RNN-ATCNN (one RNN for every AP type) under random waypoint.
"""

from dataclasses import dataclass

from hlwnet_ros.experiments.outputs import (PlotSpec, document, evaluate_claim,
                                            series_from_results, skipped_from_results)
from hlwnet_ros.experiments.paper_numbers import CLAIMS, PAPER
from hlwnet_ros.experiments.runner import ExperimentConfig, Point

NAME = 'robustness'
TITLE = 'Robustness of MS-ATCNN against mobility models (v = 2 m/s)'
PLOT = PlotSpec(TITLE, 'number of UEs', 'network throughput (Mbps)')
#: Series -> (policy, mobility model).
SERIES = {'MS-ATCNN@RWP': ('ms-atcnn', 'rwp'),
          'MS-ATCNN@Gauss-Markov': ('ms-atcnn', 'gauss-markov'),
          'MS-ATCNN@RandomWalk': ('ms-atcnn', 'random-walk'),
          'RNN-ATCNN@RWP': ('rnn-atcnn', 'rwp')}


@dataclass
class Config(ExperimentConfig):
    """The sweep of Fig. 12b."""

    duration_s: float = 5.0
    ue_counts: tuple = (20, 40, 60, 80, 100)
    """Numbers of UEs N_u."""
    speed_mps: float = 2.0
    """Average speed v-bar, m/s."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized sweep (seconds)."""
        return cls(trials=2, ue_counts=(20,), duration_s=1.0)


def points(cfg: Config) -> list:
    """One point per series and UE count."""
    return [Point(series, n, cfg.run_config(policy, mobility=mobility, ues=n,
                                            speed_mps=cfg.speed_mps))
            for series, (policy, mobility) in SERIES.items() for n in cfg.ue_counts]


def run(cfg: Config, runner) -> dict:
    """Run the sweep and return the experiment document."""
    results = runner.run(points(cfg))
    series = series_from_results(results)
    claims = [evaluate_claim(c, series) for c in CLAIMS[NAME]]
    return document(NAME, TITLE, cfg.to_dict(), series, PAPER[NAME], claims,
                    skipped=skipped_from_results(results))
