"""``hlwnet check graph``: start a small node graph and verify each node's contract.

Checks every node's topics and services (names, types, QoS), that it honours
``use_sim_time`` (reads ``/clock``, stamps in simulation time) and that it survives
malformed messages; prints a PASS/FAIL table. Exit 0 when every check passes, 1 otherwise.
"""

import json


def add_parser(subparsers):
    """Register ``check``."""
    p = subparsers.add_parser(
        'check', help='conformance checks (graph: every node\'s contract)',
        description='Start a small lockstep graph and verify each node\'s contract: the '
                    'topics and services it must offer with their types and QoS, that it '
                    'honours use_sim_time, and that it survives malformed messages.')
    sub = p.add_subparsers(dest='check_target', metavar='TARGET', title='targets')
    g = sub.add_parser('graph', help='check the node graph',
                       description='Start a small graph (every node kind) and check it.')
    g.add_argument('--ues', type=int, default=2, help='UE agents to start (default: 2)')
    g.add_argument('--policy', default='gt',
                   help='policy (default: gt, so lb_controller runs too)')
    g.add_argument('--interval', type=float, default=0.1, metavar='SECONDS',
                   help='update interval of a network-centric policy (default: 0.1)')
    g.add_argument('--option', action='append', default=[], metavar='KEY=VALUE',
                   dest='options', help='policy option (repeatable)')
    g.add_argument('--duration', type=float, default=1.0, metavar='SECONDS',
                   help='simulated time (default: 1)')
    g.add_argument('--compose', action='store_true', help='all nodes in one process')
    g.add_argument('--out', metavar='DIR', default='bags/check_graph',
                   help='folder for logs and summary, new or empty (default: '
                        'bags/check_graph)')
    g.add_argument('--overwrite', action='store_true',
                   help='replace a previous check run in --out')
    g.add_argument('--json', metavar='OUT', help='also write the checks as JSON')
    g.set_defaults(func=run)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run(args) -> int:
    """Handle ``hlwnet check graph``."""
    from hlwnet_ros.cli.simulate import parse_options
    from hlwnet_ros.engine.run_config import RunConfig, policy_schedule
    from hlwnet_ros.graph.conformance import format_checks, run_check
    from hlwnet_ros.graph.orchestrator import RunOptions
    from hlwnet_ros.output_folder import check_run_folder
    interval = args.interval if policy_schedule(args.policy) == 'network' else None
    cfg = RunConfig(policy=args.policy, interval_s=interval, ues=args.ues,
                    duration_s=args.duration, seed=1, speed_mps=2.0,
                    policy_options=parse_options(args.options))
    check_run_folder(args.out, overwrite=args.overwrite)
    opts = RunOptions(out_dir=args.out, overwrite=args.overwrite, compose=args.compose,
                      step_timeout_s=20.0)
    code, checks = run_check(cfg, opts, log=lambda text: print(text, flush=True))
    print(format_checks(checks))
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump([c.__dict__ for c in checks], fh, indent=2)
    return code
