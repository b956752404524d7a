"""``hlwnet bag``: inspect and repair recorded bags.

Examples::

    hlwnet bag info bags/run1          # topics, types, counts, duration (+ summary.json check)
    hlwnet bag info bags/run1 --json
    hlwnet bag info bags/run1 --verify # every chunk's CRC too (exit 1 naming a bad one)
    hlwnet bag recover bags/run1       # salvage into bags/run1_recovered (SIGKILL, damage)
    hlwnet bag recover bags/run1 --in-place
"""

import json
import sys

DESCRIPTION = (
    'Inspect and repair rosbag2-format bags (metadata.yaml + MCAP) written by the metrics '
    'recorder. `info` prints topics, types, message counts and the duration, and checks the '
    'counts against the run\'s summary.json (every read checks the bag\'s CRCs; a corrupt '
    'chunk is named, exit 1); `recover` salvages a bag whose recorder was killed or whose '
    'bytes were damaged: it keeps every intact chunk and writes a new bag beside the '
    'original (BAG_recovered; --in-place rewrites the original) with fresh indexes, '
    'summary and metadata.yaml.')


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
    info.add_argument('--verify', action='store_true',
                      help="also decompress every chunk and check its CRC (every read checks "
                           "the data and summary CRCs); exit 1 naming a corrupt chunk")
    info.set_defaults(func=run_info)
    rec = verbs.add_parser('recover', help='salvage a killed or corrupt bag into a new one',
                           description='Salvage every intact chunk of an MCAP file cut off '
                                       'by SIGKILL or damaged on disk, into a new bag beside '
                                       'the original (BAG_recovered; the original is left '
                                       'untouched unless --in-place), with metadata.yaml '
                                       'rebuilt from the MCAP file. Only files inside the bag '
                                       'folder are read. An intact bag is left alone unless '
                                       '--force.')
    rec.add_argument('bag', metavar='BAG', help='bag folder (bags/NAME) or its .mcap file')
    rec.add_argument('--out', metavar='DIR',
                     help='folder of the salvaged bag, new or empty (default: BAG_recovered)')
    rec.add_argument('--overwrite', action='store_true',
                     help='replace a previous salvaged bag in --out')
    rec.add_argument('--in-place', action='store_true',
                     help='rewrite the original bag instead of writing a new one')
    rec.add_argument('--force', action='store_true',
                     help='rewrite the MCAP file even if it is intact')
    rec.set_defaults(func=run_recover)
    p.set_defaults(func=lambda args: _usage(p))


def _usage(parser) -> int:
    parser.print_help(sys.stderr)
    return 2


def run_info(args) -> int:
    """``hlwnet bag info``: 0, or 1 when the counts differ from summary.json or it is corrupt."""
    from hlwnet_ros.bags.info import bag_info, format_info
    info = bag_info(args.bag, verify=args.verify)
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    bad_metadata = args.verify and info['metadata_problem']
    return 1 if info['summary_count_differences'] or bad_metadata else 0


def run_recover(args) -> int:
    """``hlwnet bag recover``."""
    from hlwnet_ros.bags.recover import recover
    report = recover(args.bag, out=args.out, in_place=args.in_place,
                     overwrite=args.overwrite, force=args.force)
    what = {'intact': 'bag is intact; nothing written',
            'metadata_rebuilt': 'MCAP file intact; metadata.yaml rebuilt',
            'recovered': 'recovered'}[report['status']]
    where = f' into {report["output"]}' if report['output'] else ''
    print(f'{report["path"]}: {what}{where}: {report["messages"]} messages on '
          f'{len(report["topics"])} topics; {report["chunks_kept"]} chunks kept, '
          f'{report["chunks_corrupt"]} corrupt chunks dropped, {report["bytes_dropped"]} '
          'trailing bytes dropped')
    for damage in report['damage']:
        print(f'  damaged: {damage}')
    return 0
