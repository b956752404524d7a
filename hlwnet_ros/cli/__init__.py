"""The ``hlwnet`` command line: one module per sub-command.

Each module ``hlwnet_ros/cli/NAME.py`` exposes ``add_parser(subparsers)``, which calls
``subparsers.add_parser('NAME', help=..., description=...)`` and
``set_defaults(func=handler)``, where ``handler(args) -> int`` returns the exit code. Module
top levels stay light (heavy imports go inside the handler) so ``hlwnet --help`` is fast.
:mod:`hlwnet_ros.cli.main` lists the modules in ``COMMANDS``.
"""
