"""The ``--ros-args`` part of a command line, parsed the way rcl parses it.

Recognised inside ``--ros-args ... [--]`` (several sections may appear):
``-p/--param [node:]name:=value``, ``--params-file FILE``, ``-r/--remap [node:]from:=to``
(``__node``, ``__ns`` and topic/service names), ``--log-level [logger:=]LEVEL``,
``-e/--enclave VALUE``, and the logging switches rcl accepts (``--enable-stdout-logs``, ...),
which are accepted and ignored. Any other flag inside a ROS section is an error, as in rcl.
Everything outside the ROS sections is left for the program (``remaining``).
"""

from dataclasses import dataclass, field

from hlwnet_ros.errors import ConfigError

ROS_ARGS = '--ros-args'
END = '--'

_SWITCHES = {'--enable-rosout-logs', '--disable-rosout-logs', '--enable-stdout-logs',
             '--disable-stdout-logs', '--enable-external-lib-logs',
             '--disable-external-lib-logs'}
_WITH_VALUE_IGNORED = {'--log-file-name', '--log-config-file', '-e', '--enclave'}


@dataclass
class RosArgs:
    """What ``--ros-args`` sections of one command line say."""

    sources: list = field(default_factory=list)
    """Parameter sources in command-line order: ``('param', node_or_None, name, text)`` or
    ``('file', path)``."""
    remaps: list = field(default_factory=list)
    """``(node_or_None, from, to)`` for topic and service names."""
    node_names: list = field(default_factory=list)
    """``(node_or_None, NAME)`` from ``-r [node:]__node:=NAME``."""
    namespaces: list = field(default_factory=list)
    """``(node_or_None, /NS)`` from ``-r [node:]__ns:=/NS``."""
    log_levels: dict = field(default_factory=dict)
    """Logger name -> level text; ``''`` is the default level."""
    remaining: list = field(default_factory=list)
    """Arguments outside every ROS section, in order."""

    def node_name(self, default: str) -> str:
        """The node name after ``__node`` remaps that apply to a node called ``default``."""
        return _last(self.node_names, default, default)

    def namespace(self, node: str, default: str) -> str:
        """The namespace after ``__ns`` remaps that apply to node ``node``."""
        return _last(self.namespaces, node, default)


def _last(rules, node, default):
    value = default
    for target_node, target in rules:
        if target_node is None or target_node == node:
            value = target
    return value


def parse_ros_args(argv) -> RosArgs:
    """Parse ``argv`` (without the program name).

    Raises:
        ConfigError: a malformed or unknown ROS argument.
    """
    out = RosArgs()
    argv = list(argv or [])
    i, in_ros = 0, False
    while i < len(argv):
        arg = argv[i]
        if arg == ROS_ARGS:
            in_ros = True
        elif in_ros and arg == END:
            in_ros = False
        elif not in_ros:
            out.remaining.append(arg)
        else:
            i = _parse_one(argv, i, out)
        i += 1
    return out


def remove_ros_args(argv) -> list:
    """``argv`` without its ROS sections (like ``rclpy.utilities.remove_ros_args``)."""
    return parse_ros_args(argv).remaining


def _value(argv, i, flag):
    if i + 1 >= len(argv):
        raise ConfigError(f'{flag} needs a value (--ros-args {flag} ...)')
    return argv[i + 1]


def _parse_one(argv, i, out):
    arg = argv[i]
    if arg in ('-p', '--param'):
        node, name, text = _split_rule(_value(argv, i, arg), arg)
        out.sources.append(('param', node, name, text))
        return i + 1
    if arg == '--params-file':
        out.sources.append(('file', _value(argv, i, arg)))
        return i + 1
    if arg in ('-r', '--remap'):
        _add_remap(out, _value(argv, i, arg))
        return i + 1
    if arg == '--log-level':
        text = _value(argv, i, arg)
        logger, sep, level = text.rpartition(':=')
        out.log_levels[logger if sep else ''] = level
        return i + 1
    if arg in _WITH_VALUE_IGNORED:
        _value(argv, i, arg)
        return i + 1
    if arg in _SWITCHES:
        return i
    raise ConfigError(f'unknown ROS argument {arg!r} after --ros-args; known: -p/--param, '
                      '--params-file, -r/--remap, --log-level, -e/--enclave')


def _split_rule(rule, flag):
    """``[node:]name:=value`` -> ``(node or None, name, value text)``."""
    lhs, sep, text = rule.partition(':=')
    if not sep or not lhs:
        raise ConfigError(f'{flag} expects name:=value, got {rule!r}')
    node, colon, name = lhs.rpartition(':')
    if not name:
        raise ConfigError(f'{flag} expects name:=value, got {rule!r}')
    return (node if colon else None), name, text


def _add_remap(out, rule):
    node, source, target = _split_rule(rule, '--remap')
    if not target:
        raise ConfigError(f'--remap expects from:=to with a non-empty target, got {rule!r}')
    if source == '__node':
        out.node_names.append((node, target))
    elif source == '__ns':
        out.namespaces.append((node, target))
    else:
        out.remaps.append((node, source, target))
