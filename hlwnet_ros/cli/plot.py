"""``hlwnet plot``: pictures of a run from a bag or a ``hlwnet simulate --trace`` file.

Examples::

    hlwnet plot bags/run1 --out plots/run1
    hlwnet simulate --policy gt --interval 0.2 --ues 20 --duration 5 --trace t.npz
    hlwnet plot t.npz --out plots/gt --no-gif
"""

DESCRIPTION = (
    'Draw a run: network throughput over time (throughput.png), every UE\'s host AP over '
    'time with handovers marked (association.png), the room with the trajectories coloured '
    'by host AP (room.png), and an animated GIF of the run (run.gif). The input is a bag '
    '(bags/NAME or its .mcap file) or a trace written by `hlwnet simulate --trace`.')


def add_parser(subparsers):
    """Register ``plot``."""
    p = subparsers.add_parser('plot', help='pictures of a run (bag or --trace file)',
                              description=DESCRIPTION)
    p.add_argument('path', metavar='PATH', help='bag folder, .mcap file, or .npz trace')
    p.add_argument('--out', metavar='DIR', help='folder for the pictures (required unless '
                   '--marker-frames is given; refused when it holds them already)')
    p.add_argument('--overwrite', action='store_true',
                   help='replace the pictures of an earlier plot in --out')
    p.add_argument('--trial', type=int, default=0,
                   help='trial of a multi-trial trace to draw (default: 0)')
    p.add_argument('--frames', type=int, default=60,
                   help='frames of the animated GIF, 2..1000 (default: 60)')
    p.add_argument('--no-gif', action='store_true', help='skip the animated GIF')
    p.add_argument('--marker-frames', metavar='DIR',
                   help='also (or only, without --out) draw every /hlwnet/markers frame of '
                        'a bag from above into DIR/frame_<ms>.png, from the markers alone')
    p.set_defaults(func=run)


def run(args) -> int:
    """Write the pictures; prints their paths."""
    from hlwnet_ros.errors import ConfigError
    frames_dir = getattr(args, 'marker_frames', None)
    if args.out is None and frames_dir is None:
        raise ConfigError('give --out DIR (or --marker-frames DIR)')
    if frames_dir is not None:  # checked first: a trace has no markers
        from hlwnet_ros.viz.marker_frames import write_frames
        for path in write_frames(args.path, frames_dir):
            print(path)
    if args.out is not None:
        from hlwnet_ros.bags.plots import plot_all
        for path in plot_all(args.path, args.out, gif=not args.no_gif, trial=args.trial,
                             frames=args.frames, overwrite=args.overwrite):
            print(path)
    return 0
