"""Parameter validators that say what they check, so it goes into the descriptor.

A node declares a parameter with a validator (``declare_parameter(name, default,
description, validator)``); a validator made here also carries its meaning as ROS
states it in a ``rcl_interfaces/msg/ParameterDescriptor``: :func:`in_range` bounds become
the descriptor's ``integer_range`` / ``floating_point_range`` (so ``ros2 param describe``
shows them and rclpy enforces them on ``ros2 param set``), and every validator's text
becomes ``additional_constraints``. A plain callable still works (its check just does not
show in the descriptor).

:func:`descriptor_fields` is what both backends build their descriptors from.
"""

import math
from dataclasses import dataclass, field

#: this package's parameter kind -> rcl_interfaces/msg/ParameterType value.
PARAMETER_TYPES = {'bool': 1, 'int': 2, 'float': 3, 'str': 4, 'bytes': 5, 'bool[]': 6,
                   'int[]': 7, 'float[]': 8, 'str[]': 9}


class Bounds:
    """``lo <= v <= hi`` (``lo < v`` with ``lo_open``): a validator and a ROS range."""

    def __init__(self, lo, hi, lo_open=False, text=None):
        self.lo, self.hi, self.lo_open = lo, hi, lo_open
        self.constraint = text or f'must be in {"(" if lo_open else "["}{lo:g}, {hi:g}]'

    def __call__(self, value):
        """``None`` if ``value`` is within the bounds, else the reason it is not."""
        if not math.isfinite(value) or (value <= self.lo if self.lo_open else value < self.lo) \
                or value > self.hi:
            return self.constraint
        return None

    def __repr__(self):
        return f'Bounds({self.lo!r}, {self.hi!r}, lo_open={self.lo_open!r})'


def in_range(lo, hi, lo_open=False, text=None):
    """Validator of ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``); its range reaches ROS.

    ``text`` replaces the reason it gives (default ``must be in [lo, hi]``).
    """
    return Bounds(lo, hi, lo_open, text)


positive = Bounds(0.0, math.inf, lo_open=True, text='must be > 0')
"""Validator of a finite value ``> 0``."""


class OneOf:
    """Validator of a value among ``options``."""

    def __init__(self, options):
        self.options = tuple(options)
        self.constraint = f'must be one of {", ".join(map(str, self.options))}'

    def __call__(self, value):
        """``None`` if ``value`` is one of the options, else the reason it is not."""
        return None if value in self.options else self.constraint


def one_of(options):
    """Validator of a value among ``options`` (listed in the descriptor's constraints)."""
    return OneOf(options)


@dataclass
class IntegerRange:
    """``rcl_interfaces/msg/IntegerRange`` where rcl_interfaces is not installed."""

    from_value: int = 0
    to_value: int = 0
    step: int = 0


@dataclass
class FloatingPointRange:
    """``rcl_interfaces/msg/FloatingPointRange`` where rcl_interfaces is not installed."""

    from_value: float = 0.0
    to_value: float = 0.0
    step: float = 0.0


@dataclass
class ParameterDescriptor:
    """``rcl_interfaces/msg/ParameterDescriptor`` (same fields) for the Cyclone backend."""

    name: str = ''
    type: int = 0
    description: str = ''
    additional_constraints: str = ''
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: list = field(default_factory=list)
    integer_range: list = field(default_factory=list)


def descriptor_fields(kind, description='', validator=None, read_only=True):
    """The descriptor of a parameter of ``kind`` as a ``{field: value}`` mapping.

    Ranges are given as ``('integer_range' | 'floating_point_range', (from, to, step))``
    under the key ``'range'`` (``None`` when the validator is not simple bounds); a
    ``ParameterDescriptor`` class of either backend is built from it by
    :func:`make_descriptor`. An integer range takes the integers inside the bounds; a
    floating point range needs both bounds finite (ROS ranges are closed: an open lower
    bound is stated in ``additional_constraints`` and checked by the validator).
    """
    out = {'type': PARAMETER_TYPES[kind], 'description': description or '',
           'additional_constraints': getattr(validator, 'constraint', '') or '',
           'read_only': bool(read_only), 'range': None}
    bounds = validator if isinstance(validator, Bounds) else None
    if bounds is not None and kind == 'int':
        lo = math.ceil(bounds.lo) if math.isfinite(bounds.lo) else -2 ** 63
        if bounds.lo_open and lo == bounds.lo:
            lo += 1
        hi = math.floor(bounds.hi) if math.isfinite(bounds.hi) else 2 ** 63 - 1
        out['range'] = ('integer_range', (int(lo), int(hi), 1))
    elif bounds is not None and kind == 'float' and math.isfinite(bounds.lo) \
            and math.isfinite(bounds.hi):
        out['range'] = ('floating_point_range', (float(bounds.lo), float(bounds.hi), 0.0))
    return out


def make_descriptor(fields, descriptor_type, integer_range_type, float_range_type):
    """A ``descriptor_type`` instance from :func:`descriptor_fields`' mapping."""
    fields = dict(fields)
    span = fields.pop('range')
    descriptor = descriptor_type(**fields)
    if span is not None:
        attr, (lo, hi, step) = span
        range_type = integer_range_type if attr == 'integer_range' else float_range_type
        setattr(descriptor, attr, [range_type(from_value=lo, to_value=hi, step=step)])
    return descriptor
