"""``hlwnet dataset atcnn|msnn``: generate a training dataset (sharded, resumable).

Example::

    hlwnet dataset atcnn --snapshots 6000 --seed 1 --out data/atcnn_ji2024

The helpers below (scenario flags, the ``msnn`` hand-off) are shared with
:mod:`hlwnet_ros.cli.train` and :mod:`hlwnet_ros.cli.evaluate`.
"""

import argparse
import importlib

from hlwnet_ros.errors import ConfigError

DESCRIPTION = (
    'Generate a labelled training dataset. `atcnn`: random static snapshots (N_u uniform, '
    'positions uniform, rates from the traffic model) labelled by game theory with N_f = all '
    'APs; every UE is one target sample. Shards are written as they finish: rerun the same '
    'command to resume after an interruption. `msnn`: update-interval labels for MSNN.')


def add_parser(subparsers):
    """Register ``dataset`` with the sub-commands ``atcnn`` and ``msnn``."""
    p = subparsers.add_parser('dataset', help='generate a training dataset (atcnn, msnn)',
                              description=DESCRIPTION)
    kinds = p.add_subparsers(dest='dataset_kind', metavar='KIND', title='datasets')
    a = kinds.add_parser(
        'atcnn', help='GT-labelled static snapshots for ATCNN',
        description='Random static snapshots labelled by GT (N_f = all APs), stored '
                    'unmirrored in shards of --shard-size snapshots; parallel over --workers '
                    'processes; resumable; deterministic by --seed.')
    add_scenario_arguments(a)
    a.add_argument('--snapshots', type=int, required=True, metavar='K',
                   help='number of snapshots (about 55 target samples each for 10..100 UEs)')
    a.add_argument('--seed', type=int, default=0, help='dataset seed (default: 0)')
    a.add_argument('--out', required=True, metavar='DIR', help='output folder')
    a.add_argument('--shard-size', type=int, default=50,
                   help='snapshots per shard file (default: 50)')
    a.add_argument('--ues-min', type=int, default=10, help='fewest UEs per snapshot (default: 10)')
    a.add_argument('--ues-max', type=int, default=100,
                   help='most UEs per snapshot, <= 100 (default: 100)')
    add_run_arguments(a)
    a.set_defaults(func=run_atcnn)
    add_msnn_subcommand(kinds, 'msnn_dataset', 'add_dataset_arguments', 'run_dataset',
                        'update-interval labels for MSNN')


def run_atcnn(args) -> int:
    """Generate (or resume) the ATCNN dataset."""
    from hlwnet_ros.learning.atcnn_dataset import build_dataset

    sc = scenario_from_args(args)
    meta = build_dataset(sc, args.out, snapshots=args.snapshots, seed=args.seed,
                         shard_size=args.shard_size, ues_range=(args.ues_min, args.ues_max),
                         workers=workers_from_args(args),
                         progress=not args.quiet)
    if not args.quiet:
        print(f'dataset {args.out}: {meta["snapshots"]} snapshots, seed {meta["seed"]}, '
              f'scenario {meta["scenario_name"]} ({meta["scenario_hash"]})')
    return 0


def add_scenario_arguments(p) -> None:
    """``--scenario`` and ``--set``."""
    p.add_argument('--scenario', default='ji2024', metavar='NAME|FILE',
                   help='scenario preset (ji2024, paper) or YAML file (default: ji2024)')
    p.add_argument('--set', action='append', default=[], metavar='FIELD=VALUE',
                   dest='overrides', help='override a scenario field (repeatable)')


def add_run_arguments(p) -> None:
    """``--workers`` and ``--quiet``."""
    p.add_argument('--workers', type=int, default=None,
                   help='worker processes (default: all cores)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')


def scenario_from_args(args):
    """The scenario named by ``--scenario`` / ``--set``."""
    from hlwnet_ros.scenario import load_scenario

    return load_scenario(args.scenario, args.overrides)


def workers_from_args(args):
    """``--workers`` validated (None = all cores)."""
    workers = getattr(args, 'workers', None)
    if workers is not None and workers < 1:
        raise ConfigError(f'--workers must be at least 1, got {workers}')
    return workers


def add_msnn_subcommand(kinds, module: str, add_name: str, run_name: str, help_text: str):
    """Register the ``msnn`` sub-command, implemented by ``hlwnet_ros.learning.MODULE``.

    The MSNN module is imported only when the sub-command runs (``hlwnet --help`` stays
    fast): the stub takes every following word, and the handler parses them with a parser
    that ``MODULE.ADD_NAME(parser)`` fills, then calls ``MODULE.RUN_NAME(args)``. So
    ``hlwnet dataset msnn --help`` prints the MSNN flags.
    """
    p = kinds.add_parser('msnn', help=help_text, description=help_text, add_help=False,
                         prefix_chars='\0')  # every word goes to `words`, --help included
    p.add_argument('words', nargs=argparse.REMAINDER, help=argparse.SUPPRESS)

    def handler(args):
        full = f'hlwnet_ros.learning.{module}'
        try:
            mod = importlib.import_module(full)
        except ModuleNotFoundError as exc:
            if exc.name != full:
                raise
            raise ConfigError(f'msnn is not available: {full} is missing') from None
        real = argparse.ArgumentParser(prog=p.prog, description=help_text)
        getattr(mod, add_name)(real)
        try:
            real_args = real.parse_args(args.words)
        except SystemExit as stop:  # --help (0) or a usage error (2)
            return 0 if stop.code in (0, None) else 2
        return getattr(mod, run_name)(real_args)
    p.set_defaults(func=handler)
    return p
