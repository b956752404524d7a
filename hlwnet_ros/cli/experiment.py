"""``hlwnet experiment NAME --out DIR``: reproduce one result of the paper (or all of them).

Examples::

    hlwnet experiment speed --out results --quick
    hlwnet experiment all --out results                 # what `make paper` runs
    hlwnet experiment speed --out results --handover-cost
    hlwnet experiment ues --out results --scheduler tcp://10.0.0.5:8786
    hlwnet experiment reproduction --out results        # REPRODUCTION.md from DIR/*.json
"""

import os
import re

from hlwnet_ros.errors import ConfigError

#: Experiment names (the keys of ``hlwnet_ros.experiments.EXPERIMENTS``), kept here so that
#: ``hlwnet --help`` need not import the experiments package.
NAMES = ('update-schemes', 'speed', 'ues', 'gap-cdf', 'intervals', 'robustness', 'runtime',
         'ablation', 'signalling', 'gap-decomposition')

DESCRIPTION = (
    'Run one experiment of the paper and write DIR/NAME.json, .csv, .png (the figure redrawn '
    'with 95 % confidence bands) and .md (our numbers beside the paper\'s, with the ratio). '
    'Trials fan out over a local process pool, or over a Dask cluster with --scheduler; '
    'finished trials are cached (keyed by config and code version) so an interrupted run '
    'resumes. `all` runs every experiment, `reproduction` writes REPRODUCTION.md from the '
    'JSON files in DIR. Experiments: ' + ', '.join(NAMES) + ' (signalling, beyond the '
    'paper: throughput and handovers vs an emulated backhaul signalling delay, lockstep '
    'node-graph runs; gap-decomposition, beyond the paper: gap-cdf\'s gap split into the '
    'fixed-interval frontier, oracle intervals and the host model).')


def add_parser(subparsers):
    """Register ``experiment``."""
    p = subparsers.add_parser('experiment', help="reproduce the paper's figures and tables",
                              description=DESCRIPTION)
    p.add_argument('name', metavar='NAME', choices=NAMES + ('all', 'reproduction'),
                   help='experiment: ' + ', '.join(NAMES) + ', all, or reproduction')
    p.add_argument('--out', required=True, metavar='DIR',
                   help='output folder (created); a rerun reuses the finished trials of the '
                        'trial cache (--cache-dir) and rewrites NAME.* in DIR from them')
    p.add_argument('--trials', type=int, metavar='K',
                   help='trials per point (default 50; gap-cdf, gap-decomposition: runs, the '
                        'first K of the same 200 draws, default 200; runtime: '
                        'snapshots per UE count, default 20; not used by ablation)')
    p.add_argument('--quick', action='store_true',
                   help='a smoke-sized sweep (fewer points, trials and seconds; <= 20 s)')
    p.add_argument('--seed', type=int, default=0, help='seed of trial 0 (default 0)')
    p.add_argument('--scenario', default='ji2024', metavar='NAME|FILE',
                   help='scenario preset or YAML file (default ji2024)')
    p.add_argument('--handover-cost', action='store_true',
                   help='turn on the handover interruption model (200 ms horizontal, 500 ms '
                        'vertical); writes NAME-handover-cost.*')
    p.add_argument('--option', action='append', default=[], metavar='KEY=VALUE',
                   dest='options', help='option for every learned policy, e.g. '
                                        'msnn_models=DIR or atcnn_model=FILE (repeatable)')
    p.add_argument('--suffix', metavar='TAG',
                   help='write NAME-TAG.* instead of NAME.* (a variant, e.g. with --option '
                        'msnn_criterion=paper --suffix paper-labels); letters, digits, -')
    p.add_argument('--workers', type=int, default=None,
                   help='local worker processes (default: all cores)')
    p.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                   help='run the trials on this Dask distributed scheduler instead')
    p.add_argument('--cache-dir', metavar='DIR',
                   help='trial cache (default $HLWNET_CACHE_DIR/trials, else DIR/.cache/trials)')
    p.add_argument('--no-cache', action='store_true', help='neither read nor write the cache')
    p.add_argument('--report', metavar='FILE',
                   help='reproduction: where to write (default REPRODUCTION.md in the source '
                        'tree, else DIR/REPRODUCTION.md)')
    p.add_argument('--quiet', action='store_true', help='no progress bar and no summary')
    p.set_defaults(func=run)


def run(args) -> int:
    """Handle ``hlwnet experiment``; returns the exit code."""
    import sys
    _check(args)
    if args.name == 'reproduction':
        from hlwnet_ros.experiments.reproduction import write_reproduction
        path = write_reproduction(args.out, args.report)
        if not args.quiet:
            print(f'wrote {path}')
        return 0
    from hlwnet_ros.experiments.cache import TrialCache, default_cache_dir
    from hlwnet_ros.experiments.runner import Runner
    cache = None if args.no_cache else TrialCache(args.cache_dir or default_cache_dir(args.out))
    runner = Runner(workers=args.workers, scheduler=args.scheduler, cache=cache,
                    progress=not args.quiet and sys.stderr.isatty())
    for name in (NAMES if args.name == 'all' else (args.name,)):
        doc, paths, wall_s = run_experiment(name, args, runner)
        if not args.quiet:
            print(f'{doc["name"]}: {wall_s:.1f} s, {runner.trials_run} trials run so far '
                  f'({cache.hits if cache else 0} cached); wrote {", ".join(map(str, paths))}')
    return 0


def run_experiment(name: str, args, runner) -> tuple:
    """Run experiment ``name`` with the flags of ``args``; returns (document, paths, seconds)."""
    import dataclasses
    import importlib
    import time
    from hlwnet_ros.experiments import EXPERIMENTS
    from hlwnet_ros.experiments.outputs import write_all
    module = importlib.import_module(EXPERIMENTS[name])
    cfg = module.Config.quick() if args.quick else module.Config()
    from hlwnet_ros.cli.simulate import parse_options
    changes = {'seed': args.seed, 'scenario': args.scenario,
               'handover_cost': args.handover_cost,
               'policy_options': parse_options(args.options)}
    if args.trials is not None:
        changes['trials'] = args.trials
    cfg = dataclasses.replace(cfg, **changes)
    cfg.load_scenario()  # a bad --scenario fails before any work
    start, cpu_before = time.perf_counter(), runner.cpu_s
    doc = module.run(cfg, runner)
    wall_s = time.perf_counter() - start
    if args.handover_cost:
        doc['name'] = f'{name}-handover-cost'
    if args.suffix:
        doc['name'] = f'{doc["name"]}-{args.suffix}'
    doc['variant_of'] = name
    doc['wall_s'] = wall_s
    doc['trial_cpu_s'] = runner.cpu_s - cpu_before
    doc['quick'] = bool(args.quick)
    paths = write_all(args.out, doc, module.PLOT)
    extra = getattr(module, 'write_extra', None)  # e.g. a figure with a second panel
    if extra is not None:
        paths += [p for p in extra(args.out, doc) if p not in paths]
    return doc, paths, wall_s


def _check(args) -> None:
    if args.trials is not None and not 1 <= args.trials <= 10000:
        raise ConfigError(f'--trials = {args.trials} is out of range [1, 10000]')
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers must be at least 1, got {args.workers}')
    if args.scheduler is not None and '://' not in args.scheduler:
        raise ConfigError(f'--scheduler must be a Dask address like tcp://HOST:PORT, got '
                          f'{args.scheduler!r}')
    if args.suffix is not None and not re.fullmatch(r'[A-Za-z0-9][A-Za-z0-9-]*', args.suffix):
        raise ConfigError(f'--suffix {args.suffix!r}: use letters, digits and -')
    if args.name == 'reproduction' and not os.path.isdir(args.out):
        raise ConfigError(f'--out {args.out}: no such folder (run the experiments first)')
