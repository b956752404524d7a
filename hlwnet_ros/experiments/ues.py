"""``ues``: MS-ATCNN against GT@Aver and SSS vs the number of UEs (paper Fig. 11).

The methods of :mod:`.speed` (MS-ATCNN with its runtime, GT@Aver ideal / practical /
practical-measured, SSS with the standard handover) at N_u = 10, 20, ..., 100 and
v = 5 m/s. GT's runtime grows with N_u (the authors' 15 ms at 10 UEs to 1.96 s at 100), so
its practical throughput falls as the network grows while the learned methods' does not.
Aver is MS-ATCNN's measured mean interval at each N_u (or Table III's 443 ms).
"""

from dataclasses import dataclass

from hlwnet_ros.experiments.outputs import PlotSpec
from hlwnet_ros.experiments.runner import ExperimentConfig
from hlwnet_ros.experiments.speed import sweep

NAME = 'ues'
TITLE = 'Network throughput versus the number of UEs (v = 5 m/s)'
PLOT = PlotSpec(TITLE, 'number of UEs', 'network throughput (Mbps)')


@dataclass
class Config(ExperimentConfig):
    """The sweep of Fig. 11."""

    ue_counts: tuple = (10, 20, 30, 40, 50, 60, 70, 80, 90, 100)
    """Numbers of UEs N_u."""
    speed_mps: float = 5.0
    """Average speed v-bar, m/s."""
    aver: str = 'measured'
    """GT's interval: MS-ATCNN's measured mean (``measured``) or Table III (``paper``)."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized sweep (seconds)."""
        return cls(trials=2, ue_counts=(20,), duration_s=1.0)


def run(cfg: Config, runner) -> dict:
    """Run the sweep over UE counts and return the experiment document."""
    return sweep(cfg, runner, NAME, TITLE, cfg.ue_counts, lambda x: x,
                 lambda x: cfg.speed_mps)
