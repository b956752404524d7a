"""``intervals``: MS-ATCNN's average update interval vs the average speed (paper Table III).

The mean of every interval the MSNNs produced in the runs (N_u = 50, v = 1..5 m/s, no
runtime), for both label criteria the MSNNs were trained on: ``MS-ATCNN`` (the default
models: the authors' instantaneous ``ji2024`` criterion at dG = 10 %, issue 13) and
``MS-ATCNN (paper labels)`` (the paper's interval-average criterion, dG = 5 %). ``ci95`` is
over the trials' own mean intervals. The paper's table comes from the authors' MSNNs,
trained on ji2024-criterion labels, and is the mean MSNN output at t = 0
(get_Average_UTI.py); the series ``... (mean at t = 0)`` measure that definition too
(one-step runs), so the two definitions can be told apart.
"""

from dataclasses import dataclass

from hlwnet_ros.experiments import paper_numbers as paper
from hlwnet_ros.experiments.outputs import (PlotSpec, claim_row, document, series_from_results,
                                            skipped_from_results, value_at)
from hlwnet_ros.experiments.runner import ExperimentConfig, Point

NAME = 'intervals'
TITLE = 'Average update interval of MS-ATCNN (N_u = 50)'
PLOT = PlotSpec(TITLE, 'average speed (m/s)', 'mean update interval (ms)')
#: Series name -> policy options ({} = the default criterion, shared with the MS-ATCNN
#: points of ``update-schemes`` through the trial cache).
CRITERIA = {'MS-ATCNN': {}, 'MS-ATCNN (paper labels)': {'msnn_criterion': 'paper'}}
#: The authors' definition of the same number: the mean MSNN output at t = 0 over random
#: draws (one-step runs record only the first interval of every UE).
AT_T0 = ' (mean at t = 0)'


@dataclass
class Config(ExperimentConfig):
    """The sweep of Table III."""

    speeds: tuple = (1, 2, 3, 4, 5)
    """Average speeds v-bar, m/s."""
    ues: int = 50
    """Number of UEs."""

    @classmethod
    def quick(cls) -> 'Config':
        """A smoke-sized sweep (seconds)."""
        return cls(trials=2, speeds=(1, 5), duration_s=1.0)


def points(cfg: Config) -> list:
    """One MS-ATCNN point per criterion and speed."""
    step_s = cfg.load_scenario().step_s
    points = []
    for series, options in CRITERIA.items():
        for suffix, duration in (('', cfg.duration_s), (AT_T0, step_s)):
            points += [Point(series + suffix, v, cfg.run_config(
                'ms-atcnn', ues=cfg.ues, speed_mps=float(v), duration_s=duration,
                policy_options=dict(options))) for v in cfg.speeds]
    return points


def gate(series: dict, name: str) -> dict:
    """Table III check of one series: within +-25 % at every speed, and decreasing."""
    ours = [value_at(series, name, v) for v in paper.SPEEDS]
    if any(y is None for y in ours):
        return claim_row(f'{name}: within 25 % of Table III at 1..5 m/s and decreasing',
                         None, None)
    worst = max(abs(y / t - 1.0) for y, t in zip(ours, paper.TABLE_III_MS))
    decreasing = all(a > b for a, b in zip(ours, ours[1:]))
    row = claim_row(f'{name}: largest deviation from Table III (fraction); decreasing = '
                    f'{decreasing}', None, worst, ('<=', paper.INTERVAL_TOLERANCE))
    row['passed'] = bool(row['passed'] and decreasing)
    row['gate'] = None  # informational; the gate is 'at least one criterion' (see run)
    return row


def run(cfg: Config, runner) -> dict:
    """Run both criteria and return the experiment document."""
    results = runner.run(points(cfg))
    series = series_from_results(results, value='mean_interval', scale=1000.0)
    claims = [claim_row(f'{name} at {v} m/s (ms)', t, value_at(series, name, v))
              for name in CRITERIA for v, t in zip(paper.SPEEDS, paper.TABLE_III_MS)
              if v in cfg.speeds]
    gates = [gate(series, name) for name in CRITERIA]
    either = claim_row('at least one criterion within 25 % of Table III and decreasing', None,
                       float(sum(bool(g['passed']) for g in gates)), ('>=', 1))
    claims += gates + [either]
    throughput = series_from_results(results)
    return document(NAME, TITLE, cfg.to_dict(), series, paper.PAPER[NAME], claims,
                    skipped=skipped_from_results(results), paper_note=paper.NOTES[NAME],
                    throughput_mbps={n: b['y'] for n, b in throughput.items()})
