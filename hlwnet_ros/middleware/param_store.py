"""The parameters of one node: overrides from the command line, declaration, validation.

Both backends' nodes keep their parameters here, so a bad value fails the same way
everywhere: a :class:`~hlwnet_ros.errors.ConfigError` whose message names the node, the
parameter, the value, where the value came from and what was expected; the node's main
turns it into exit code 2.
"""

from dataclasses import dataclass

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import params as P
from hlwnet_ros.middleware.param_checks import (PARAMETER_TYPES, FloatingPointRange,
                                                IntegerRange, ParameterDescriptor,
                                                descriptor_fields, make_descriptor)


@dataclass
class Parameter:
    """A declared parameter (``.value`` as in rclpy)."""

    name: str
    value: object
    type_name: str
    """``bool int float str bytes`` or ``T[]``."""
    description: str = ''
    source: str = 'default'
    """Where ``value`` came from (for messages)."""
    descriptor: object = None
    """Its :class:`~.param_checks.ParameterDescriptor` (rclpy's fields)."""


def validate_value(validator, value):
    """``None`` if ``validator`` accepts ``value``, else the reason it gives."""
    if validator is None:
        return None
    try:
        verdict = validator(value)
    except (ConfigError, ValueError, TypeError) as exc:
        return str(exc)
    if verdict is None or verdict is True:
        return None
    if verdict is False:
        return 'rejected by the validator'
    return str(verdict)


class ParameterStore:
    """Declared parameters of node ``fqn`` plus the overrides aimed at it.

    Args:
        fqn: fully qualified node name, e.g. ``'/ap_3'``.
        ros_args: the parsed :class:`~hlwnet_ros.middleware.ros_args.RosArgs`.
        overrides: programmatic overrides ``{name: value}`` (applied last).
    """

    def __init__(self, fqn, ros_args, overrides=None):
        self.fqn = fqn
        self._node_name = fqn.rsplit('/', 1)[-1]
        self._overrides = {}
        self._direct = set()
        self._declared = {}
        self._asked = set()
        for source in ros_args.sources:
            self._apply_source(source)
        for name, value in (overrides or {}).items():
            self._overrides[name] = (value, 'parameter_overrides')

    def _apply_source(self, source):
        if source[0] == 'param':
            _, node, name, text = source
            if node is not None and node != self._node_name:
                return
            self._overrides[name] = (P.parse_value(text), f'--ros-args -p {name}:={text}')
            self._direct.add(name)
            return
        path = source[1]
        for key, values in P.load_params_file(path):
            if P.node_key_matches(key, self.fqn):
                for name, value in values.items():
                    self._overrides[name] = (value, f'--params-file {path} ({key})')

    def declare(self, name, default, description='', validator=None, descriptor=None,
                ignore_override=False, read_only=False) -> Parameter:
        """Declare ``name`` with ``default`` (which fixes its type); apply any override.

        Args:
            name: parameter name (``letters_digits`` parts separated by dots).
            default: default value; its type is the parameter's type. A list default
                declares an array parameter.
            description: one line for ``--help``-style listings.
            validator: ``callable(value)`` returning ``None``/``True`` when the value is fine,
                ``False`` or a reason string when it is not (it may also raise ``ValueError``
                or ``ConfigError``).
            descriptor: a ``ParameterDescriptor`` (rclpy's meaning: its description and
                ranges; ``read_only`` refuses :meth:`set`); built from ``description`` and
                ``validator`` when ``None`` (:func:`~.param_checks.descriptor_fields`).
            ignore_override: rclpy's: take ``default`` whatever the command line says.
            read_only: for a built descriptor: refuse :meth:`set`.

        Raises:
            ConfigError: the override has the wrong type, or the validator rejects the value.
        """
        P.check_name(name)
        self._asked.add(name)
        if name in self._declared:
            raise ConfigError(f'parameter {name!r} of node {self.fqn} is declared twice')
        if default is None:
            raise TypeError(f'parameter {name!r}: a default value is required (it sets the type)')
        kind = P.type_name(default)
        value, source = default, 'default'
        if name in self._overrides and not ignore_override:
            value, source = self._overrides[name]
        if descriptor is None:
            descriptor = make_descriptor(descriptor_fields(kind, description, validator,
                                                           read_only),
                                         ParameterDescriptor, IntegerRange, FloatingPointRange)
        descriptor.name = name
        if not descriptor.dynamic_typing:  # typed by the default, as rclpy does
            descriptor.type = PARAMETER_TYPES[kind]
        typed = self._checked(name, kind, value, source, validator)
        reason = _out_of_range(descriptor, typed)
        if reason is not None:
            raise ConfigError(f'parameter {name!r} of node {self.fqn} = {typed!r} (from '
                              f'{source}) is invalid: {reason}')
        param = Parameter(name, typed, kind, descriptor.description or description, source,
                          descriptor)
        self._declared[name] = (param, validator)
        return param

    def _checked(self, name, kind, value, source, validator):
        typed = P.coerce(value, kind)
        if typed is None:
            raise ConfigError(f'parameter {name!r} of node {self.fqn} must be '
                              f'{P.describe_type(kind)}; got {value!r} from {source}')
        reason = validate_value(validator, typed)
        if reason is not None:
            raise ConfigError(f'parameter {name!r} of node {self.fqn} = {typed!r} (from '
                              f'{source}) is invalid: {reason}')
        return typed

    def get(self, name) -> Parameter:
        """The declared parameter ``name``."""
        try:
            return self._declared[name][0]
        except KeyError:
            raise ConfigError(f'parameter {name!r} of node {self.fqn} is not declared') \
                from None

    def has(self, name) -> bool:
        """Whether ``name`` is declared."""
        return name in self._declared

    def set(self, name, value) -> Parameter:
        """Change a declared parameter at run time (type and validator checked)."""
        param, validator = self._declared.get(name, (None, None))
        if param is None:
            raise ConfigError(f'parameter {name!r} of node {self.fqn} is not declared')
        if param.descriptor is not None and param.descriptor.read_only:
            raise ConfigError(f'parameter {name!r} of node {self.fqn} is read-only')
        param.value = self._checked(name, param.type_name, value, 'set', validator)
        param.source = 'set'
        return param

    def declared(self):
        """All declared parameters, in declaration order."""
        return [param for param, _ in self._declared.values()]

    def unused_overrides(self):
        """Names given with ``-p`` that no declaration used (likely typos)."""
        return sorted(self._direct - self._asked)


def _out_of_range(descriptor, value):
    """Why ``value`` is outside ``descriptor``'s range (closed, as rclpy checks), or ``None``."""
    for span in list(getattr(descriptor, 'integer_range', None) or ()) + \
            list(getattr(descriptor, 'floating_point_range', None) or ()):
        lo, hi = sorted((span.from_value, span.to_value))
        if isinstance(value, (int, float)) and not isinstance(value, bool) \
                and not lo <= value <= hi:
            return f'out of range [{lo}, {hi}]'
    return None
