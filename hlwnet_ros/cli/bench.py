"""``hlwnet bench TARGET [...] --json OUT``: speed benchmarks, printed and saved as JSON."""

import importlib
import json
import os

from hlwnet_ros.bench import TARGETS
from hlwnet_ros.errors import ConfigError


def add_parser(subparsers):
    """Register ``bench``."""
    p = subparsers.add_parser(
        'bench', help='run speed benchmarks (gt, sss, engine, atcnn, msnn, graph)',
        description='Time the hot paths. Each row gives the median, min and max in '
                    'microseconds; several targets run side by side in one call.')
    p.add_argument('targets', nargs='+', metavar='TARGET',
                   help='one or more of: ' + ', '.join(TARGETS))
    p.add_argument('--json', metavar='OUT', help='write the rows as a JSON list to OUT')
    p.add_argument('--quick', action='store_true', help='fewer repeats (smoke runs)')
    p.add_argument('--backend', choices=('rclpy', 'cyclonedds', 'both'), default=None,
                   help='graph: the middleware the graph rows run on (both: one after the '
                        'other, rows named [rclpy] / [cyclonedds]; default: '
                        'HLWNET_MIDDLEWARE)')
    p.set_defaults(func=run)


def run(args) -> int:
    """Run the requested benchmarks and print a table."""
    for target in args.targets:
        if target not in TARGETS:
            raise ConfigError(f'unknown bench target {target!r}; choose from '
                              f'{", ".join(TARGETS)}')
    if args.json and not os.path.isdir(os.path.dirname(os.path.abspath(args.json))):
        raise ConfigError(f'--json: the folder of {args.json} does not exist')
    rows = []
    for target in args.targets:
        try:
            module = importlib.import_module(TARGETS[target])
        except ModuleNotFoundError as exc:
            raise ConfigError(f'bench target {target!r} is not available: {exc}') from None
        if target == 'graph' and getattr(args, 'backend', None):
            chosen = ('cyclonedds', 'rclpy') if args.backend == 'both' else args.backend
            rows.extend(module.run(quick=args.quick, backends=chosen))
        else:
            rows.extend(module.run(quick=args.quick))
    print(f'{"name":<28} {"ues":>5} {"median_us":>12} {"min_us":>12} {"max_us":>12}')
    for r in rows:
        print(f'{r["name"]:<28} {r["ues"]:>5} {r["median_us"]:>12.2f} {r["min_us"]:>12.2f} '
              f'{r["max_us"]:>12.2f}')
    if args.json:
        try:
            with open(args.json, 'w', encoding='utf-8') as fh:
                json.dump(rows, fh, indent=2)
        except OSError as exc:
            raise ConfigError(f'--json: cannot write {args.json}: {exc}') from None
    return 0
