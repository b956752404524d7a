"""``hlwnet bag``: inspect and repair recorded bags.

Examples::

    hlwnet bag info bags/run1          # topics, types, counts, duration (+ summary.json check)
    hlwnet bag info bags/run1 --json
    hlwnet bag recover bags/run1       # after the recorder was killed (SIGKILL)
"""

import json
import sys

DESCRIPTION = (
    'Inspect and repair rosbag2-format bags (metadata.yaml + MCAP) written by the metrics '
    'recorder. `info` prints topics, types, message counts and the duration, and checks the '
    'counts against the run\'s summary.json; `recover` rebuilds a bag whose recorder was '
    'killed: it keeps every complete chunk and rewrites the indexes, summary and '
    'metadata.yaml.')


def add_parser(subparsers):
    """Register ``bag`` with its ``info`` and ``recover`` sub-commands."""
    p = subparsers.add_parser('bag', help='inspect (info) or repair (recover) a recorded bag',
                              description=DESCRIPTION)
    verbs = p.add_subparsers(dest='bag_command', metavar='VERB', title='verbs')
    info = verbs.add_parser('info', help='topics, types, counts and duration of a bag',
                            description='Print what a bag holds, like `ros2 bag info`, and '
                                        'compare its counts with summary.json (exit 1 if '
                                        'they differ).')
    info.add_argument('bag', metavar='BAG', help='bag folder (bags/NAME) or its .mcap file')
    info.add_argument('--json', action='store_true', help='print the facts as JSON')
    info.set_defaults(func=run_info)
    rec = verbs.add_parser('recover', help='make a killed recorder\'s bag readable again',
                           description='Rebuild an MCAP file cut off by SIGKILL (keeps every '
                                       'complete chunk) and regenerate metadata.yaml. An '
                                       'intact bag is left alone unless --force.')
    rec.add_argument('bag', metavar='BAG', help='bag folder (bags/NAME) or its .mcap file')
    rec.add_argument('--force', action='store_true',
                     help='rewrite the MCAP file even if it was finalised')
    rec.set_defaults(func=run_recover)
    p.set_defaults(func=lambda args: _usage(p))


def _usage(parser) -> int:
    parser.print_help(sys.stderr)
    return 2


def run_info(args) -> int:
    """``hlwnet bag info``: 0, or 1 when the counts differ from summary.json."""
    from hlwnet_ros.bags.info import bag_info, format_info
    info = bag_info(args.bag)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 1 if info['summary_count_differences'] else 0


def run_recover(args) -> int:
    """``hlwnet bag recover``."""
    from hlwnet_ros.bags.recover import recover
    report = recover(args.bag, force=args.force)
    what = {'intact': 'bag is intact; nothing to do',
            'metadata_rebuilt': 'MCAP file intact; metadata.yaml regenerated',
            'recovered': 'recovered'}[report['status']]
    print(f'{report["path"]}: {what}: {report["messages"]} messages on '
          f'{len(report["topics"])} topics; {report["chunks_kept"]} chunks kept, '
          f'{report["chunks_corrupt"]} corrupt chunks dropped, {report["bytes_dropped"]} '
          'trailing bytes dropped')
    return 0
