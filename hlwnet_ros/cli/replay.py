"""``hlwnet replay``: republish a bag onto a live graph, or check its metrics offline.

Examples::

    hlwnet replay bags/run1                 # recorded timing, /clock included
    hlwnet replay bags/run1 --rate 5        # five times faster
    hlwnet replay bags/run1 --check         # recompute the metrics, compare summary.json
"""

import json
import sys

DESCRIPTION = (
    'Republish a recorded bag with its recorded timing (scaled by --rate), /clock included, so '
    'other nodes (use_sim_time:=true) can consume it; or, with --check, recompute the run\'s '
    'metrics from the bag alone and compare them with the recorded summary.json: exit 0 when '
    'equal, 1 naming every differing key.')


def add_parser(subparsers):
    """Register ``replay``."""
    p = subparsers.add_parser('replay', help='republish a bag, or --check its metrics',
                              description=DESCRIPTION)
    p.add_argument('bag', metavar='BAG', help='bag folder (bags/NAME) or its .mcap file')
    p.add_argument('--rate', type=float, default=1.0,
                   help='playback speed factor in (0, 1000] (default: 1)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='replay only these topics')
    p.add_argument('--delay', type=float, default=1.0, metavar='SECONDS',
                   help='wait this long after creating the publishers, so subscribers can '
                        'match (default: 1)')
    p.add_argument('--foxglove', nargs='?', const='127.0.0.1:8765', default=None,
                   metavar='[HOST:]PORT',
                   help='also serve the replay over Foxglove\'s WebSocket protocol (markers, '
                        'poses, throughput, metrics, handover events; default '
                        '127.0.0.1:8765, loopback unless HOST says otherwise)')
    p.add_argument('--check', action='store_true',
                   help='do not publish: recompute the metrics offline and compare them with '
                        'summary.json')
    p.add_argument('--summary', metavar='PATH',
                   help='summary.json to compare with (default: the one in the bag folder)')
    p.add_argument('--json', action='store_true', help='with --check: print the result as JSON')
    p.set_defaults(func=run)


def run(args) -> int:
    """Replay or check; returns the exit code."""
    if args.check:
        return _check(args)
    from hlwnet_ros.bags.replay import Replayer, check_rate
    check_rate(args.rate)
    server = _foxglove(args) if args.foxglove is not None else None
    replayer = Replayer(args.bag, rate=args.rate, topics=args.topics, delay_s=args.delay,
                        foxglove=server)
    try:
        stats = replayer.run()
    finally:
        if server is not None:
            server.close()
    if replayer.run_id is not None:
        print(f'restamped with the live graph\'s run id {replayer.run_id:#x} (declare this '
              'replay to it: hlwnet run --allow-writer hlwnet_replay)')
    print(f'replayed {stats["messages"]} messages on {len(stats["published"])} topics: '
          f'{stats["sim_s"]:.3f} s of sim time in {stats["wall_s"]:.3f} s')
    return 0


def _foxglove(args):
    """The Foxglove server of ``--foxglove``, with a channel per live topic in the bag."""
    from hlwnet_ros.bags.reader import BagReader
    from hlwnet_ros.viz.foxglove_server import LIVE_TOPICS, FoxgloveServer, parse_address
    host, port = parse_address(args.foxglove, '--foxglove')
    with BagReader(args.bag) as bag:
        types = {t: typ for t, typ in bag.topic_types().items() if t in LIVE_TOPICS}
    server = FoxgloveServer(types, host, port)
    print(f'Foxglove WebSocket: ws://{host}:{server.port} ({", ".join(sorted(types))})',
          flush=True)
    return server


def _check(args) -> int:
    from hlwnet_ros.bags.offline_metrics import check_bag
    result = check_bag(args.bag, args.summary)
    if args.json:
        print(json.dumps({'equal': result.equal, 'differences': result.differences,
                          'compared': result.compared, 'skipped': result.skipped}, indent=2))
    elif result.equal:
        print(f'{args.bag}: the metrics recomputed from the bag equal summary.json '
              f'({len(result.compared)} keys compared'
              + (f'; not in summary.json: {", ".join(result.skipped)}' if result.skipped
                 else '') + ')')
    else:
        print(f'{args.bag}: {len(result.differences)} differences from summary.json:',
              file=sys.stderr)
        for line in result.differences:
            print(f'  {line}', file=sys.stderr)
    return 0 if result.equal else 1
