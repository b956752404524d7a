"""The paper's evaluation, reproduced: one module per figure or table, a shared runner.

Each experiment module (CleanRL style, readable top to bottom) holds ``NAME``, ``TITLE``,
``PLOT``, a ``Config`` dataclass with a ``quick()`` variant, and ``run(cfg, runner) ->
document``; :mod:`.runner` fans trials out (process pool or Dask) through the trial cache
(:mod:`.cache`), :mod:`.outputs` writes JSON/CSV/PNG/MD, :mod:`.paper_numbers` holds what
the paper states and :mod:`.reproduction` writes REPRODUCTION.md from the results.
"""

#: ``hlwnet experiment NAME`` -> module, in the paper's order.
EXPERIMENTS = {
    'update-schemes': 'hlwnet_ros.experiments.update_schemes',
    'speed': 'hlwnet_ros.experiments.speed',
    'ues': 'hlwnet_ros.experiments.ues',
    'gap-cdf': 'hlwnet_ros.experiments.gap_cdf',
    'intervals': 'hlwnet_ros.experiments.intervals',
    'robustness': 'hlwnet_ros.experiments.robustness',
    'runtime': 'hlwnet_ros.experiments.runtime',
    'ablation': 'hlwnet_ros.experiments.ablation',
    'signalling': 'hlwnet_ros.experiments.signalling',
    'gap-decomposition': 'hlwnet_ros.experiments.gap_decomposition',
}
