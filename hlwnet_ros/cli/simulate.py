r"""``hlwnet simulate``: run a load-balancing policy in the engine and report its metrics.

Example::

    hlwnet simulate --scenario ji2024 --policy gt --interval 0.44 --ues 50 --speed 5 \\
        --mobility rwp --duration 10 --seed 1 --trials 6 --json out.json --trace out.npz
"""

import json
import os
import sys

from hlwnet_ros.errors import ConfigError

DESCRIPTION = (
    'Simulate a hybrid LiFi/WiFi network under one load-balancing policy. Network-centric '
    'policies (sss, gt, atcnn) decide for all UEs every --interval seconds; user-centric ones '
    'set each UE\'s own update interval (no --interval). Trial k uses seed + k; trials run in '
    'parallel over all cores. Prints a short summary; --json writes every metric and the full '
    'configuration, --trace the per-step associations, throughputs and positions.')


def add_parser(subparsers):
    """Register ``simulate``."""
    p = subparsers.add_parser('simulate', help='run a policy in the simulation engine',
                              description=DESCRIPTION)
    p.add_argument('--scenario', default='ji2024', metavar='NAME|FILE',
                   help='scenario preset (ji2024, paper) or YAML file (default: ji2024)')
    p.add_argument('--set', action='append', default=[], metavar='FIELD=VALUE',
                   dest='overrides', help='override a scenario field (repeatable)')
    p.add_argument('--policy', required=True,
                   help='load-balancing policy (see `hlwnet policies`), e.g. gt, sss')
    p.add_argument('--interval', type=float, metavar='SECONDS',
                   help='update interval of a network-centric policy, seconds (required for '
                        'sss, gt, atcnn; rejected for user-centric policies)')
    p.add_argument('--option', action='append', default=[], metavar='KEY=VALUE',
                   dest='options', help='policy option, e.g. msnn_criterion=paper '
                   '(repeatable)')
    add_msnn_criterion_flag(p)
    p.add_argument('--ues', type=int, default=50, help='number of UEs, 1..500 (default: 50)')
    p.add_argument('--speed', type=float, default=1.0, metavar='M_PER_S',
                   help='average UE speed in (0, 5] m/s (default: 1)')
    p.add_argument('--mobility', default='rwp',
                   help='mobility model: rwp, gauss-markov, random-walk (default: rwp)')
    p.add_argument('--duration', type=float, default=10.0, metavar='SECONDS',
                   help='simulated time per trial, seconds (default: 10)')
    p.add_argument('--seed', type=int, default=0, help='seed of trial 0 (default: 0)')
    p.add_argument('--trials', type=int, default=1, help='number of trials (default: 1)')
    p.add_argument('--workers', type=int, default=None,
                   help='worker processes for the trials (default: all cores)')
    p.add_argument('--condition-info', default='oracle', choices=('oracle', 'last-reported'),
                   help='what a decision knows about the other UEs (default: oracle)')
    p.add_argument('--runtime-lag', default='ideal', choices=('ideal', 'measured', 'ji2024'),
                   help='delay from snapshot to effect: none, our measured runtime, or the '
                        "authors' runtimes (default: ideal)")
    p.add_argument('--json', metavar='OUT', help='write every metric and the config to OUT')
    p.add_argument('--trace', metavar='OUT.npz', help='write the per-step trace to OUT.npz')
    p.add_argument('--quiet', action='store_true', help='no progress bar and no summary')
    p.set_defaults(func=run)


def add_msnn_criterion_flag(p) -> None:
    """``--msnn-criterion``: which shipped MSNN labels ``ms-atcnn`` uses (shared with ``run``)."""
    p.add_argument('--msnn-criterion', choices=MSNN_CRITERIA, default=None,
                   help='MSNN models of ms-atcnn: trained on the authors\' instantaneous '
                        'labels at dG 10 %% (ji2024, the default) or the paper\'s '
                        'interval-average ones (paper); the same as --option '
                        'msnn_criterion=...')


#: Label criteria of the shipped MSNN models (MODEL.md section 8.2).
MSNN_CRITERIA = ('paper', 'ji2024')


def policy_options(args) -> dict:
    """``--option`` items plus ``--msnn-criterion`` (ConfigError when they contradict)."""
    options = parse_options(args.options)
    criterion = getattr(args, 'msnn_criterion', None)
    if criterion is not None:
        given = options.get('msnn_criterion', criterion)
        if given != criterion:
            raise ConfigError(f'--msnn-criterion {criterion} contradicts --option '
                              f'msnn_criterion={given}')
        options['msnn_criterion'] = criterion
    return options


def parse_options(items) -> dict:
    """Parse ``['key=value', ...]`` policy options (values as YAML scalars)."""
    import yaml
    out = {}
    for item in items or ():
        if '=' not in item:
            raise ConfigError(f'--option expects key=value, got {item!r}')
        key, text = item.split('=', 1)
        try:
            out[key.strip()] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f'--option {key}: cannot parse {text!r} ({exc})') from None
    return out


def build_config(args):
    """The :class:`RunConfig` described by the parsed arguments (ConfigError if invalid)."""
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.scenario import load_scenario
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers must be at least 1, got {args.workers}')
    scenario = load_scenario(args.scenario, args.overrides)
    return RunConfig(policy=args.policy, interval_s=args.interval, ues=args.ues,
                     speed_mps=args.speed, mobility=args.mobility, duration_s=args.duration,
                     seed=args.seed, trials=args.trials, condition_info=args.condition_info,
                     runtime_lag=args.runtime_lag, scenario=scenario,
                     policy_options=policy_options(args))


def run(args) -> int:
    """Handle ``hlwnet simulate``; returns the exit code."""
    from hlwnet_ros.engine.trials import simulate
    cfg = build_config(args)
    for flag, path in (('--json', args.json), ('--trace', args.trace)):
        if path and not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            raise ConfigError(f'{flag}: the folder of {path} does not exist')
    progress = not args.quiet and sys.stderr.isatty()
    out = simulate(cfg, progress=progress, workers=args.workers, trace_path=args.trace)
    if args.json:
        try:
            with open(args.json, 'w', encoding='utf-8') as fh:
                json.dump(out, fh, indent=2)
                fh.write('\n')
        except OSError as exc:
            raise ConfigError(f'--json: cannot write {args.json}: {exc}') from None
    if not args.quiet:
        print(format_summary(out))
    return 0


def format_summary(out: dict) -> str:
    """A few human-readable lines of the ``simulate`` JSON."""
    cfg = out['config']
    ci = out['throughput_ci95_mbps']
    interval = out['mean_update_interval_s']
    ho = out['handovers']
    lines = [
        f"{cfg['policy']} on {cfg['scenario']['name']}: {cfg['ues']} UEs, "
        f"{cfg['speed_mps']:g} m/s {cfg['mobility']}, {cfg['duration_s']:g} s x "
        f"{cfg['trials']} trial(s), seed {cfg['seed']}",
        f"throughput    {out['throughput_mbps']:.1f}"
        + (f' +/- {ci:.1f} Mbps (95 % CI)' if ci is not None else ' Mbps'),
        f"satisfaction  {out['satisfaction']:.3f}",
        f"handovers     {ho['total']:.1f} per run (hho {ho['hho']:.1f}, vho {ho['vho']:.1f}); "
        f"{out['handovers_per_ue_per_s']:.3f} per UE per s",
        f"LB executions {out['lb_executions_per_ue']:.1f} per UE; "
        f"{out['lb_executions_per_ue_per_s']:.2f} per UE per s"
        + (f'; mean interval {interval:.3f} s' if interval is not None else ''),
    ]
    return '\n'.join(lines)
