"""The ``hlwnet`` entry point: an argparse dispatcher over the sub-command modules.

Exit codes: 0 success; 2 a bad flag or configuration (argparse usage errors and
:class:`~hlwnet_ros.errors.ConfigError`); another :class:`~hlwnet_ros.errors.HlwnetError`
exits with its ``exit_code``; 130 on Ctrl-C.
"""

import argparse
import importlib
import os
import sys
import textwrap

from hlwnet_ros import __version__
from hlwnet_ros.errors import HlwnetError

#: Sub-command modules in ``--help`` order; each exposes ``add_parser(subparsers)``. Only
#: modules that exist belong here: an import error must be loud, never skipped.
COMMANDS = (
    'hlwnet_ros.cli.scenario',
    'hlwnet_ros.cli.policies',
    'hlwnet_ros.cli.channel',
    'hlwnet_ros.cli.simulate',
    'hlwnet_ros.cli.dataset',
    'hlwnet_ros.cli.train',
    'hlwnet_ros.cli.evaluate',
    'hlwnet_ros.cli.bench',
    'hlwnet_ros.cli.doctor',
    'hlwnet_ros.cli.bag',
    'hlwnet_ros.cli.replay',
    'hlwnet_ros.cli.plot',
    'hlwnet_ros.cli.run',
    'hlwnet_ros.cli.check',
    'hlwnet_ros.cli.experiment',
)

DESCRIPTION = textwrap.fill(
    'MS-ATCNN resource and mobility management for hybrid LiFi and WiFi networks '
    '(Ji & Wu, arXiv 2403.16823): scenarios, channel maps, load-balancing policies, '
    'simulations and benchmarks.', width=79)

EPILOG = """\
examples:
  hlwnet scenario list
  hlwnet scenario show ji2024
  hlwnet scenario show paper --set step_s=0.001
  hlwnet simulate --ues 20 --duration 5 --policy gt --interval 0.5 --speed 2
  hlwnet bench gt sss --quick

Run `hlwnet COMMAND --help` for the options of one command.
"""

EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell convention
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE: output piped into `head` and closed


def build_parser() -> argparse.ArgumentParser:
    """The ``hlwnet`` parser with every sub-command in :data:`COMMANDS` registered."""
    parser = argparse.ArgumentParser(
        prog='hlwnet', description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND', title='commands')
    for module_name in COMMANDS:
        importlib.import_module(module_name).add_parser(subparsers)
    return parser


def main(argv=None) -> int:
    """Run ``hlwnet`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help, --version (0) or a usage error (2)
        return _exit_code(stop)
    if getattr(args, 'func', None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except HlwnetError as err:
        print(f'hlwnet: error: {err}', file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print('hlwnet: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # Point stdout at devnull so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


def _exit_code(stop: SystemExit) -> int:
    if stop.code is None:
        return 0
    return stop.code if isinstance(stop.code, int) else 2


if __name__ == '__main__':
    sys.exit(main())
