r"""``hlwnet run``: the simulation as a ROS 2 node graph, one process per node.

Example::

    hlwnet run --ues 20 --policy ms-atcnn --speed 5 --duration 10 --seed 1 \\
        --mode lockstep --out bags/demo

Takes the scenario, policy, mobility, seed and condition-information flags of
``hlwnet simulate`` with the same defaults (except ``--ues``, 20 here). ``--mode realtime
--rtf R`` paces the simulator by the wall clock; ``--signalling-delay 5ms[:2ms]`` delays
each handover admission at its target AP (docs/node_graph.md). Exit codes: 0 every
node ran to the end; 1 the run failed; 2 a bad flag; 3 the run completed degraded (a node
was lost; ``<out>/summary.json`` says which).
"""

import argparse
import time

DESCRIPTION = (
    'Run one trial as a node graph over the middleware (rclpy and Fast DDS, or the Cyclone '
    'DDS fallback with HLWNET_MIDDLEWARE=cyclonedds): room_sim, one access_point per AP, '
    'one ue_agent per UE, lb_controller for '
    'network-centric policies such as gt, metrics_recorder and visualizer (the markers), '
    'each its own process '
    '(--compose: all in one). Waits until every node and endpoint is discovered, runs in '
    'lockstep (the simulator advances when every node has finished the step) or in realtime '
    '(--mode realtime: the wall clock paces the steps at --rtf, decisions take effect when '
    'their messages arrive), stops the nodes and prints a summary. In lockstep with oracle '
    'condition information and ideal runtime lag it reproduces `hlwnet simulate` (same '
    'seed). --signalling-delay emulates a backhaul delay of each handover admission. '
    "Writes OUT/summary.json (the keys of `hlwnet simulate --json` plus a 'graph' section), "
    'OUT/params.yaml, OUT/logs/*.log and the bag into a new or empty folder OUT '
    '(--overwrite replaces a previous run there).')

#: Flags shared with ``hlwnet simulate`` (same names, defaults and meaning).
SHARED_FLAGS = ('--scenario', '--set', '--policy', '--interval', '--option', '--ues',
                '--speed', '--mobility', '--duration', '--seed', '--condition-info',
                '--runtime-lag', '--msnn-criterion')
DEFAULT_UES = 20
MAX_WAIT_S = 3600.0
"""Upper bound of --discovery-timeout and --step-timeout (a finite wait the nodes can arm)."""
MAX_RUN_S = 7 * 86400.0
"""Upper bound of --run-timeout."""
MIN_RTF, MAX_RTF = 1e-3, 1e3
"""Bounds of --rtf: a 10 ms step paced over 10 s at the slowest, 10 us at the fastest."""
DEFAULT_FOXGLOVE = '127.0.0.1:8765'


def add_scenario_flags(p, ues_default: int) -> None:
    """The flags ``hlwnet run`` shares with ``hlwnet simulate`` (tests compare the two)."""
    p.add_argument('--scenario', default='ji2024', metavar='NAME|FILE',
                   help='scenario preset (ji2024, paper) or YAML file (default: ji2024)')
    p.add_argument('--set', action='append', default=[], metavar='FIELD=VALUE',
                   dest='overrides', help='override a scenario field (repeatable)')
    p.add_argument('--policy', required=True,
                   help='load-balancing policy (see `hlwnet policies`), e.g. ms-atcnn, gt')
    p.add_argument('--interval', type=float, metavar='SECONDS',
                   help='update interval of a network-centric policy, seconds (required for '
                        'sss, gt, atcnn; rejected for user-centric policies)')
    p.add_argument('--option', action='append', default=[], metavar='KEY=VALUE',
                   dest='options', help='policy option, e.g. msnn_criterion=5 (repeatable)')
    p.add_argument('--ues', type=int, default=ues_default,
                   help=f'number of UEs, 1..500 (default: {ues_default})')
    p.add_argument('--speed', type=float, default=1.0, metavar='M_PER_S',
                   help='average UE speed in (0, 5] m/s (default: 1)')
    p.add_argument('--mobility', default='rwp',
                   help='mobility model: rwp, gauss-markov, random-walk (default: rwp)')
    p.add_argument('--duration', type=float, default=10.0, metavar='SECONDS',
                   help='simulated time, seconds (default: 10)')
    p.add_argument('--seed', type=int, default=0, help='seed of the trial (default: 0)')
    p.add_argument('--condition-info', default='oracle', choices=('oracle', 'last-reported'),
                   help='what a decision knows about the other UEs (default: oracle)')
    p.add_argument('--runtime-lag', default='ideal', choices=('ideal', 'measured', 'ji2024'),
                   help='delay from snapshot to effect: none, our measured runtime, or the '
                        "authors' runtimes (default: ideal)")
    from hlwnet_ros.cli.simulate import add_msnn_criterion_flag
    add_msnn_criterion_flag(p)


def add_parser(subparsers):
    """Register ``run``."""
    p = subparsers.add_parser('run', help='run the simulation as a ROS 2 node graph',
                              description=DESCRIPTION)
    add_scenario_flags(p, DEFAULT_UES)
    p.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'),
                   help='lockstep: the simulator advances a step when every node has '
                        'finished it (default; equals `hlwnet simulate`); realtime: the '
                        'wall clock paces the steps and decisions take effect when their '
                        'messages arrive')
    p.add_argument('--rtf', type=float, default=None, metavar='R',
                   help='realtime: target real-time factor, sim seconds per wall second, '
                        'in [0.001, 1000] (default: 1)')
    p.add_argument('--signalling-delay', default=None, metavar='DELAY[:JITTER]',
                   help='emulated backhaul delay of each handover admission at the target '
                        'AP, e.g. 5ms or 5ms:2ms (jitter uniform +/-, seeded); a bare number '
                        'is ms; sim time in lockstep, wall time in realtime (default: 0)')
    p.add_argument('--out', metavar='DIR', default=None,
                   help='output folder, new or empty (default: bags/run_YYYYmmdd_HHMMSS); '
                        'a non-empty one is refused before anything is written')
    p.add_argument('--overwrite', action='store_true',
                   help='replace the whole previous run in --out (every file of it)')
    p.add_argument('--compose', action='store_true',
                   help='run every node in one process (like a component container)')
    p.add_argument('--discovery-timeout', type=float, default=120.0, metavar='S',
                   help='seconds to wait for every node and endpoint (default: 120)')
    p.add_argument('--step-timeout', type=float, default=30.0, metavar='S',
                   help='seconds a node may miss a lockstep phase before it is declared '
                        'lost, at most 3600 (default: 30)')
    p.add_argument('--run-timeout', type=float, default=None, metavar='S',
                   help='wall-clock limit of the run after discovery (default: 120 s + '
                        '0.5 s per step)')
    p.add_argument('--no-markers', action='store_true',
                   help='leave out the visualizer node (/hlwnet/markers, /hlwnet/ue_poses, '
                        '/hlwnet/satisfaction; on by default, recorded in the bag)')
    p.add_argument('--foxglove', nargs='?', const=DEFAULT_FOXGLOVE, default=None,
                   metavar='[HOST:]PORT',
                   help='serve the run live over Foxglove\'s WebSocket protocol (Foxglove, '
                        f'Lichtblick: Open connection); default {DEFAULT_FOXGLOVE}, loopback '
                        'unless HOST says otherwise')
    p.add_argument('--domain', default=None, metavar='ID|auto',
                   help='ROS domain id of the graph (default: $ROS_DOMAIN_ID or 0); auto = '
                        'the first id no DDS participant on this host uses. A domain where '
                        'another graph is live is refused (exit 2)')
    p.add_argument('--allow-writer', action='append', default=[], metavar='NODE',
                   help='a node of yours that publishes into the graph (it reads the run id '
                        'from /hlwnet/topology; `hlwnet replay` onto the graph is '
                        'hlwnet_replay); any other writer of a graph topic stops the run '
                        '(exit 3)')
    p.add_argument('--quiet', action='store_true', help='print nothing but errors')
    p.set_defaults(func=run)


def build_config(args):
    """The :class:`RunConfig` of the parsed flags (validated as ``hlwnet simulate``'s)."""
    from hlwnet_ros.cli.simulate import build_config as simulate_config
    return simulate_config(argparse.Namespace(**vars(args), trials=1, workers=None))


def options_from(args):
    """The :class:`~hlwnet_ros.graph.orchestrator.RunOptions` of the parsed flags."""
    from hlwnet_ros.errors import ConfigError
    from hlwnet_ros.graph.orchestrator import RunOptions
    from hlwnet_ros.output_folder import check_run_folder
    for flag, value, most in (('--discovery-timeout', args.discovery_timeout, MAX_WAIT_S),
                              ('--step-timeout', args.step_timeout, MAX_WAIT_S),
                              ('--run-timeout', args.run_timeout, MAX_RUN_S)):
        if value is not None and not value > 0:
            raise ConfigError(f'{flag} must be > 0 seconds; got {value}')
        if value is not None and not value <= most:  # inf and nan too
            raise ConfigError(f'{flag} must be at most {most:g} seconds; got {value}')
    mode, rtf = getattr(args, 'mode', 'lockstep'), getattr(args, 'rtf', None)
    if rtf is not None and mode != 'realtime':
        raise ConfigError('--rtf applies to --mode realtime only')
    rtf = 1.0 if rtf is None else rtf
    if not MIN_RTF <= rtf <= MAX_RTF:  # nan fails too
        raise ConfigError(f'--rtf must be in [{MIN_RTF:g}, {MAX_RTF:g}]; got {rtf}')
    if mode == 'realtime' and args.runtime_lag != 'ideal':
        raise ConfigError(f'--runtime-lag {args.runtime_lag}: in --mode realtime the '
                          "decisions' runtime delays them for real; leave --runtime-lag ideal")
    from hlwnet_ros.nodes.signalling_delay import parse_signalling_delay
    delay, jitter = parse_signalling_delay(getattr(args, 'signalling_delay', None))
    out = args.out or time.strftime('bags/run_%Y%m%d_%H%M%S')
    check_run_folder(out, overwrite=args.overwrite)  # refused before anything is written
    markers = not getattr(args, 'no_markers', False)
    foxglove = getattr(args, 'foxglove', None)
    if foxglove is not None:
        if not markers:
            raise ConfigError('--foxglove is served by the visualizer: drop --no-markers')
        from hlwnet_ros.viz.foxglove_server import parse_address
        foxglove = parse_address(foxglove, '--foxglove')
    return RunOptions(out_dir=out, overwrite=args.overwrite, compose=args.compose, mode=mode,
                      rtf=rtf,
                      signalling_delay_s=delay, signalling_jitter_s=jitter,
                      discovery_timeout_s=args.discovery_timeout,
                      step_timeout_s=args.step_timeout, run_timeout_s=args.run_timeout,
                      markers=markers, foxglove=foxglove,
                      allow_writers=tuple(_check_writers(getattr(args, 'allow_writer', []))))


def _check_writers(names) -> list:
    from hlwnet_ros.middleware.names import check_node_name
    return [check_node_name(name) for name in names]


def apply_domain(value, log=print) -> None:
    """``--domain``: set ``ROS_DOMAIN_ID`` for this run (``auto``: a free one)."""
    import os
    from hlwnet_ros.errors import ConfigError
    if value is None:
        return
    if value == 'auto':
        from hlwnet_ros.graph.domain_guard import free_domain
        domain = free_domain()
        log(f'--domain auto: ROS domain {domain}')
    else:
        try:
            domain = int(value)
        except ValueError:
            raise ConfigError(f'--domain must be an integer in [0, 232] or auto; got '
                              f'{value!r}') from None
        if not 0 <= domain <= 232:
            raise ConfigError(f'--domain must be an integer in [0, 232] or auto; got {domain}')
    os.environ['ROS_DOMAIN_ID'] = str(domain)


def run(args) -> int:
    """Handle ``hlwnet run``; returns the exit code."""
    import sys
    from hlwnet_ros.graph.orchestrator import run_graph
    from hlwnet_ros.graph.run_report import format_table
    opts = options_from(args)
    cfg = build_config(args)
    log = (lambda *a, **k: None) if args.quiet else (lambda text: print(text, flush=True))
    apply_domain(getattr(args, 'domain', None), log)
    outcome = run_graph(cfg, opts, log=log)
    if not args.quiet and outcome.summary is not None:
        print(format_table(outcome))
    stream = sys.stdout if outcome.exit_code == 0 else sys.stderr
    if outcome.exit_code or not args.quiet:
        print(f'hlwnet run: {outcome.message} ({opts.out_dir})', file=stream)
    return outcome.exit_code
