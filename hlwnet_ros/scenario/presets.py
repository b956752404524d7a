"""Named scenario presets and loading a scenario from a preset, a YAML file and overrides."""

import dataclasses
import os

import yaml

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.scenario.config import Scenario, allowed_values

#: The authors' published set-up (their code and saved SINR table, MODEL.md): the defaults
#: of :class:`Scenario`. Their bugs are fixed, not copied (wall normals in the NLoS cosines).
JI2024 = Scenario(name='ji2024')

#: The paper's own equations: LiFi capacity (B/2)*log2(1 + e/(2*pi)*SINR) and interference
#: from every other LiFi AP.
PAPER = Scenario(name='paper', lifi_capacity='paper', lifi_interference='full')

PRESETS = {'ji2024': JI2024, 'paper': PAPER}

PRESET_SUMMARIES = {
    'ji2024': "the authors' code and saved SINR table: Shannon 20 MHz for all APs, 4-colour "
              'LiFi reuse, LoS cut at the FOV, uniform WiFi fading, SINR clipped to [-20, 70] dB',
    'paper': "the paper's equations: LiFi capacity (B/2)log2(1+e/(2pi)SINR), interference "
             'from all other LiFi APs',
}


#: Field name -> declared type (``float``, ``int``, ``bool``, ``str`` or their names).
_FIELD_TYPES = {f.name: f.type for f in dataclasses.fields(Scenario)}

#: How :class:`Scenario` words a value of the wrong type (after the field name).
_TYPE_ERROR_STARTS = ('must be a number', 'must be finite', 'must be an integer',
                      'must be a string')


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a mapping with the same key twice.

    PyYAML keeps the last value of a repeated key; in a scenario file that hides a typo'd
    or pasted-over setting, so it is an error here.
    """

    def construct_mapping(self, node, deep=False):
        """The mapping of ``node``; ConfigError on a repeated key."""
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise ConfigError(f'key {key!r} appears twice (line '
                                  f'{key_node.start_mark.line + 1})')
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_yaml_file(path, what='file'):
    """The YAML document of ``path`` (safe tags only, no repeated keys).

    Errors say where in the file the problem is but never quote the file: a binary or
    private file given by mistake is not echoed to the terminal.

    Raises:
        ConfigError: unreadable, not UTF-8 text, not YAML, or a key repeated.
    """
    try:
        with open(path, encoding='utf-8') as fh:
            return yaml.load(fh, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader
    except OSError as exc:
        raise ConfigError(f'cannot read {what} {path}: {exc.strerror or exc}') from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{what} {path} is not UTF-8 text (byte {exc.start}); expected '
                          'YAML') from None
    except ConfigError as exc:
        raise ConfigError(f'{what} {path}: {exc}') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or type(exc).__name__
        raise ConfigError(f'{what} {path} is not valid YAML{where}: {problem}') from None


def _typed(name: str, value):
    """``value`` for field ``name``, an int widened to float for float fields.

    YAML reads ``3`` as an int; widening keeps ``physics_hash()`` the same for 3 and 3.0.
    """
    if _FIELD_TYPES[name] in (float, 'float') and isinstance(value, int) \
            and not isinstance(value, bool):
        return float(value)
    return value


def _coerce(name: str, text: str):
    """Convert an ``--set field=value`` string to the field's type."""
    if name not in _FIELD_TYPES:
        raise ConfigError(f'unknown scenario field {name!r} (see `hlwnet scenario show ji2024`)')
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'cannot parse value for {name}: {text!r} ({exc})') from None
    if _FIELD_TYPES[name] in (str, 'str') and not isinstance(value, str):
        value = str(text)
    return _typed(name, value)


def _build(base: Scenario, values: dict) -> Scenario:
    """``base`` with ``values`` applied; a bad value's error also states the allowed values."""
    try:
        return dataclasses.replace(base, **values)
    except ConfigError as exc:
        # A value of the wrong type is reported as "FIELD must be a number, got ...":
        # add the field's range, which the range and choice messages already state.
        name, _, rest = str(exc).partition(' ')
        if name in values and rest.startswith(_TYPE_ERROR_STARTS):
            raise ConfigError(f'{exc} (allowed: {allowed_values(name)})') from None
        raise
    except TypeError as exc:
        raise ConfigError(str(exc)) from None


def parse_overrides(items) -> dict:
    """Parse ``['field=value', ...]`` into a dict of typed values."""
    out = {}
    for item in items or ():
        if '=' not in item:
            raise ConfigError(f'--set expects field=value, got {item!r}')
        key, text = item.split('=', 1)
        key = key.strip()
        out[key] = _coerce(key, text.strip())
    return out


def load_scenario(name_or_file: str = 'ji2024', overrides=None) -> Scenario:
    """Build a scenario from a preset name or a YAML file, then apply ``overrides``.

    Args:
        name_or_file: a preset name (``ji2024``, ``paper``) or a path to a YAML mapping of
            field names to values; the mapping may name a ``base`` preset (default ji2024).
        overrides: a dict of field values or a list of ``field=value`` strings.

    Raises:
        ConfigError: unknown preset, unreadable or malformed YAML, unknown field, or a value of
            the wrong type or out of range (the message names the field).
    """
    if name_or_file in PRESETS:
        base, values = PRESETS[name_or_file], {}
    elif os.path.isfile(name_or_file):
        values = read_yaml_file(name_or_file, 'scenario file')
        if values is None:
            values = {}
        if not isinstance(values, dict):
            raise ConfigError(f'scenario file {name_or_file} must hold a mapping of fields')
        base_name = values.pop('base', 'ji2024')
        if base_name not in PRESETS:
            raise ConfigError(f'{name_or_file}: unknown base preset {base_name!r}; '
                              f'choose from {", ".join(PRESETS)}')
        base = PRESETS[base_name]
        values.setdefault('name', os.path.splitext(os.path.basename(name_or_file))[0])
    else:
        raise ConfigError(f'unknown scenario {name_or_file!r}: not a preset '
                          f'({", ".join(PRESETS)}) nor an existing YAML file')
    if isinstance(overrides, dict):
        values.update(overrides)
    else:
        values.update(parse_overrides(overrides))
    unknown = sorted(set(values) - set(_FIELD_TYPES))
    if unknown:
        raise ConfigError(f'unknown scenario field(s): {", ".join(unknown)}')
    return _build(base, {key: _typed(key, val) for key, val in values.items()})
