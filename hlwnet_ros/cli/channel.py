"""``hlwnet channel map``: build the SINR map of a scenario, save it, optionally draw it."""

from hlwnet_ros.errors import ConfigError


def add_parser(subparsers):
    """Register ``channel`` and its sub-command ``map``."""
    p = subparsers.add_parser(
        'channel', help='the physical channel: build and inspect the SINR map',
        description='Physical channel tools. `channel map` evaluates the LiFi/WiFi model '
                    'at every cell centre of a grid and writes the SINR map.')
    sub = p.add_subparsers(dest='channel_command', metavar='COMMAND')
    sub.required = True
    m = sub.add_parser(
        'map', help='compute the SINR map (nx, ny, APs) and save it as .npz',
        description='Evaluate the channel model of a scenario at the cell centres '
                    '(x = res/2, 3res/2, ... along axis 0, y along axis 1) and write '
                    'sinr_db (nx, ny, A) in dB, clipped to [sinr_min_db, sinr_max_db], APs in '
                    'the paper order (LiFi 1..16, WiFi last), plus the x and y centres and '
                    'the physics hash. The map is taken from / stored in the SINR-map cache.',
        epilog='example: hlwnet channel map --scenario ji2024 --resolution 0.1 '
               '--out sinr.npz --png sinr.png')
    m.add_argument('--scenario', default='ji2024', metavar='NAME|FILE',
                   help='preset name (ji2024, paper) or a scenario YAML file (default: ji2024)')
    m.add_argument('--set', dest='overrides', action='append', default=[],
                   metavar='FIELD=VALUE', help='override a scenario field (repeatable)')
    m.add_argument('--resolution', type=float, default=None, metavar='M',
                   help='cell size in metres (default: the scenario channel_resolution_m)')
    m.add_argument('--out', metavar='FILE.npz', help='write the map to this .npz file')
    m.add_argument('--png', metavar='FILE',
                   help='draw the best-AP SINR heatmap and the SSS association map')
    m.add_argument('--cache-dir', metavar='DIR', default=None,
                   help='SINR-map cache folder (default $HLWNET_CACHE_DIR or '
                        '~/.cache/hlwnet_ros)')
    m.add_argument('--no-cache', action='store_true',
                   help='always rebuild the map; do not read or write the cache')
    m.set_defaults(func=run_map)


def run_map(args) -> int:
    """Handler of ``channel map``: build the map, write ``--out`` and ``--png``."""
    import numpy as np

    from hlwnet_ros.physics import sinr_map
    from hlwnet_ros.scenario import load_scenario

    if not args.out and not args.png:
        raise ConfigError('channel map: give --out FILE.npz and/or --png FILE')
    if args.out and not args.out.endswith('.npz'):
        raise ConfigError(f'--out must name a .npz file, got {args.out!r}')
    overrides = list(args.overrides or [])
    if args.resolution is not None:
        _check_resolution(args.resolution)
        overrides.append(f'channel_resolution_m={args.resolution!r}')
    sc = load_scenario(args.scenario, overrides)
    the_map = sinr_map.build(sc) if args.no_cache else sinr_map.load_or_build(sc, args.cache_dir)
    if args.out:
        try:
            np.savez(args.out, sinr_db=the_map.sinr_db, x=the_map.x_centres,
                     y=the_map.y_centres, physics_hash=np.asarray(the_map.physics_hash),
                     resolution=the_map.resolution, scenario=np.asarray(sc.name))
        except OSError as exc:
            raise ConfigError(f'--out: cannot write {args.out} ({exc})') from None
        print(f'wrote {args.out}: sinr_db {the_map.shape} (scenario {sc.name}, '
              f'physics hash {the_map.physics_hash})')
    if args.png:
        from hlwnet_ros.physics.map_plot import plot_map
        try:
            plot_map(the_map, sc, args.png)
        except OSError as exc:
            raise ConfigError(f'--png: cannot write {args.png} ({exc})') from None
        print(f'wrote {args.png}')
    return 0


def _check_resolution(resolution_m: float) -> None:
    """Reject a ``--resolution`` outside the range of ``channel_resolution_m``."""
    from hlwnet_ros.scenario import Scenario, allowed_values

    try:
        Scenario(channel_resolution_m=float(resolution_m))
    except ConfigError:
        raise ConfigError(f'--resolution must be in {allowed_values("channel_resolution_m")} '
                          f'metres, got {resolution_m}') from None
