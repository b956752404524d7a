"""Node parameters: ROS-style typing of ``-p`` values and params files, declaration, checks.

Values are typed as rcl's YAML parser types them (``rcl_yaml_param_parser``): a quoted
scalar is a string; an unquoted one is a bool if it is one of ``true/false/yes/no/on/off/y/n``
(in the three capitalisations rcl accepts), else an int if ``strtol(.., 0)`` takes all of it
(so ``0x10`` is 16 and ``010`` is 8), else a double if ``strtod`` does (``1e3``, ``.inf``,
``.nan``), else a string. A flow sequence is an array whose items all have one type.

Params files (``--params-file``) hold ``node_key: {ros__parameters: {...}}`` (or the nested
``/ns: {node: {ros__parameters: ...}}`` form); nested mappings become dotted names. A node
key matches a node's fully qualified name with ``*`` (one name token, or part of one) and
``/**`` (any number of tokens) wildcards. Sources apply in command-line order and later
values win. A declared parameter takes its type from its default; an int is accepted for a
float parameter; anything else of the wrong type, or a value its validator rejects, raises
:class:`~hlwnet_ros.errors.ConfigError` naming the parameter, the value and where it came
from.
"""

import math
import numbers
import re

import yaml

from hlwnet_ros.errors import ConfigError

_TRUE = {'Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'}
_FALSE = {'N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'}
_INT = re.compile(r'[+-]?(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)')
_SPECIAL_FLOATS = {'.nan', '.NaN', '.NAN', '.inf', '.Inf', '.INF', '+.inf', '+.Inf', '+.INF',
                   '-.inf', '-.Inf', '-.INF'}
_INT64 = (-2 ** 63, 2 ** 63 - 1)
_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*')
_STR_TAG = 'tag:yaml.org,2002:str'
_TYPE_WORDS = {'bool': 'true or false', 'int': 'an integer', 'float': 'a number',
               'str': 'a string', 'bytes': 'bytes', 'bool[]': 'a list of true/false values',
               'int[]': 'a list of integers', 'float[]': 'a list of numbers',
               'str[]': 'a list of strings'}


def scalar_value(text: str, quoted: bool = False):
    """Type one YAML scalar as rcl does (see the module docstring)."""
    if quoted:
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if _INT.fullmatch(text):
        sign = -1 if text.startswith('-') else 1
        digits = text.lstrip('+-')
        base = 16 if digits[:2].lower() == '0x' else 8 if digits.startswith('0') else 10
        value = sign * int(digits, base) if digits not in ('0', '') else 0
        if _INT64[0] <= value <= _INT64[1]:
            return value
    return _float_or_string(text)


def _float_or_string(text):
    if '_' in text or not text.strip():
        return text
    body = text[1:] if text in _SPECIAL_FLOATS and text.startswith('.') else text
    body = body.replace('.inf', 'inf').replace('.Inf', 'inf').replace('.INF', 'inf')
    try:
        return float(body)
    except ValueError:
        pass
    if body.lstrip('+-')[:2].lower() == '0x':  # strtod reads hex floats such as 0x1p3
        try:
            return float.fromhex(body)
        except ValueError:
            pass
    return text


def parse_value(text: str):
    """A ``-p name:=TEXT`` value: one YAML scalar or flow sequence, typed as rcl does.

    Raises:
        ConfigError: TEXT is not valid YAML, or a sequence mixes types.
    """
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f'cannot parse parameter value {text!r}: {exc}') from None
    if node is None:
        return ''
    return _node_value(node, text)


def _node_value(node, where):
    if isinstance(node, yaml.ScalarNode):
        return scalar_value(node.value, quoted=_is_string_node(node))
    if isinstance(node, yaml.SequenceNode):
        items = [_node_value(item, where) for item in node.value]
        if any(isinstance(item, list) for item in items):
            raise ConfigError(f'nested sequences are not parameter values ({where})')
        if len({_scalar_type(item) for item in items}) > 1:
            raise ConfigError(f'a parameter array must hold one type, got {items!r} ({where})')
        return items
    raise ConfigError(f'a mapping is not a parameter value ({where})')


def _is_string_node(node):
    if node.style in ("'", '"'):
        return True
    implicit = yaml.resolver.Resolver().resolve(yaml.ScalarNode, node.value, (True, False))
    return node.tag == _STR_TAG and implicit != _STR_TAG  # an explicit !!str tag


def load_params_file(path):
    """``[(node_key, {name: value})]`` of a ROS 2 params file, in file order.

    Raises:
        ConfigError: the file is missing, not YAML, or not in the params-file layout.
    """
    try:
        with open(path, encoding='utf-8') as fh:
            root = yaml.compose(fh, Loader=yaml.SafeLoader)
    except OSError as exc:
        raise ConfigError(f'--params-file {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'--params-file {path}: not valid YAML: {exc}') from None
    if root is None:
        return []
    if not isinstance(root, yaml.MappingNode):
        raise ConfigError(f'--params-file {path}: the top level must map node names to '
                          '{ros__parameters: ...}')
    entries = []
    _collect_nodes(root, '', path, entries)
    return entries


def _collect_nodes(mapping, prefix, path, entries):
    for key_node, value_node in mapping.value:
        key = key_node.value
        if key == 'ros__parameters':
            if not isinstance(value_node, yaml.MappingNode):
                raise ConfigError(f'--params-file {path}: ros__parameters of {prefix!r} must '
                                  'be a mapping')
            params = {}
            _flatten(value_node, '', params, f'{path} [{prefix}]')
            entries.append((prefix or '/**', params))
        elif isinstance(value_node, yaml.MappingNode):
            _collect_nodes(value_node, _join_key(prefix, key), path, entries)
        else:
            raise ConfigError(f'--params-file {path}: expected ros__parameters under '
                              f'{_join_key(prefix, key)!r}')


def _join_key(prefix, key):
    key = key.strip('/') if prefix else key
    return f'{prefix.rstrip("/")}/{key}' if prefix else key


def _flatten(mapping, prefix, out, where):
    for key_node, value_node in mapping.value:
        name = f'{prefix}.{key_node.value}' if prefix else str(key_node.value)
        if isinstance(value_node, yaml.MappingNode):
            _flatten(value_node, name, out, where)
        else:
            out[name] = _node_value(value_node, f'{where} {name}')


def node_key_matches(key: str, fqn: str) -> bool:
    """Whether a params-file node key (``/**``, ``/ns/*``, ``ap_*``, ...) names node ``fqn``."""
    if not key.startswith('/'):
        key = '/' + key
    pattern = ''
    for token in re.split(r'(/\*\*|\*)', key):
        if token == '/**':
            pattern += '(/[^/]+)*'
        elif token == '*':
            pattern += '[^/]*'
        else:
            pattern += re.escape(token)
    return re.fullmatch(pattern, fqn) is not None


def type_name(value) -> str:
    """Parameter type of a Python value: ``bool int float str bytes`` or ``T[]``."""
    if isinstance(value, (list, tuple)):
        kinds = {_scalar_type(v) for v in value}
        if len(kinds) != 1:
            raise TypeError(f'a parameter array needs items of one type, got {value!r}')
        return kinds.pop() + '[]'
    return _scalar_type(value)


def _scalar_type(value):
    if isinstance(value, bool) or type(value).__name__ == 'bool_':
        return 'bool'
    if isinstance(value, numbers.Integral):
        return 'int'
    if isinstance(value, numbers.Real):
        return 'float'
    if isinstance(value, str):
        return 'str'
    if isinstance(value, (bytes, bytearray)):
        return 'bytes'
    raise TypeError(f'unsupported parameter value {value!r}')


def describe_type(kind: str) -> str:
    """``'int[]'`` -> ``'a list of integers'`` (for error messages)."""
    return _TYPE_WORDS[kind]


def coerce(value, kind: str):
    """``value`` as parameter type ``kind``, or ``None`` if it does not fit."""
    if kind.endswith('[]'):
        if not isinstance(value, (list, tuple)):
            return None
        items = [coerce(v, kind[:-2]) for v in value]
        return None if any(v is None for v in items) else items
    try:
        actual = _scalar_type(value)
    except TypeError:
        return None
    if actual == kind:
        return {'bool': bool, 'int': int, 'float': float}.get(kind, lambda v: v)(value)
    if kind == 'float' and actual == 'int':
        return float(value)
    return None


def check_name(name: str) -> None:
    """Reject parameter names ROS would not accept."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(f'invalid parameter name {name!r}: use letters, digits and _ in '
                          'dot-separated parts that do not start with a digit')


def is_finite_number(value) -> bool:
    """True for a finite int or float (handy inside validators)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)
