"""The emulated backhaul delay of handover admission (``hlwnet run --signalling-delay``).

A target AP does not commit an admitted UE at once but ``delay`` later, with a jitter
uniform in ``[-jitter, +jitter]``; the UE keeps its old AP until then (make-before-break).
Each handover draws its own jitter from a generator seeded by ``(seed, ap_id,
handover_id)``, so the delays do not depend on the order in which requests arrive, and the
same seed gives the same delays in every run.

* **Lockstep** (sim time): the AP commits the UE at the first step whose sim time is at
  least the request's sim time plus the delay (:func:`commit_step`); a zero delay commits
  in the request's own step, as without the option.
* **Realtime** (wall time): the AP commits the UE ``delay`` seconds of wall clock after it
  received the request.

The release at the old AP is not delayed: it happens once the target has committed, when
the UE is already served by its new AP, so delaying it would only keep the old AP's share
reserved longer, which the paper's model has no notion of. Initial associations (no old
AP) are not delayed either: they are the network's state before step 0.

Text form of the option: ``DELAY[:JITTER]``, each a number with an optional unit ``us``,
``ms`` or ``s``; a bare number is milliseconds (``5``, ``5ms``, ``0.005s`` are the same).
"""

import math
import re

import numpy as np

from hlwnet_ros.engine.scheduler import lag_steps
from hlwnet_ros.errors import ConfigError

FLAG = '--signalling-delay'
UNITS_S = {'us': 1e-6, 'ms': 1e-3, 's': 1.0}
MAX_DELAY_S = 60.0
"""Largest delay accepted, seconds (a longer one is a typo, not a backhaul)."""
_VALUE = re.compile(r'^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(us|ms|s)?\s*$')


def parse_duration_s(text: str, what: str = FLAG) -> float:
    """Seconds of ``'5'`` (ms), ``'5ms'``, ``'0.005s'`` or ``'500us'``.

    Raises:
        ConfigError: not a non-negative finite number with an optional unit (names ``what``).
    """
    match = _VALUE.match(str(text))
    if not match:
        raise ConfigError(f'{what}: {text!r} is not a duration; write e.g. 5, 5ms, 0.005s or '
                          '500us (a bare number is milliseconds)')
    value = float(match.group(1)) * UNITS_S[match.group(2) or 'ms']
    if not math.isfinite(value) or value > MAX_DELAY_S:
        raise ConfigError(f'{what}: {text!r} must be at most {MAX_DELAY_S:g} s')
    return value


def parse_signalling_delay(text) -> tuple:
    """``(delay_s, jitter_s)`` of ``DELAY[:JITTER]`` (``None`` or ``''``: no delay).

    Raises:
        ConfigError: a malformed or negative value, or a jitter larger than the delay.
    """
    if text is None or not str(text).strip():
        return 0.0, 0.0
    parts = str(text).split(':')
    if len(parts) > 2:
        raise ConfigError(f'{FLAG}: expected DELAY[:JITTER], e.g. 5ms:2ms; got {text!r}')
    if parts[0].strip().startswith('-') or (len(parts) == 2 and
                                            parts[1].strip().startswith('-')):
        raise ConfigError(f'{FLAG}: the delay and the jitter must be >= 0; got {text!r}')
    delay = parse_duration_s(parts[0])
    jitter = parse_duration_s(parts[1]) if len(parts) == 2 else 0.0
    check_delay(delay, jitter, FLAG)
    return delay, jitter


def check_delay(delay_s: float, jitter_s: float, what: str) -> None:
    """Raise a ConfigError (naming ``what``) unless ``0 <= jitter_s <= delay_s``, both finite."""
    if not (math.isfinite(delay_s) and math.isfinite(jitter_s)) or delay_s < 0 or \
            jitter_s < 0:
        raise ConfigError(f'{what}: the delay and the jitter must be finite and >= 0; got '
                          f'{delay_s:g} s and {jitter_s:g} s')
    if jitter_s > delay_s:
        raise ConfigError(f'{what}: the jitter ({jitter_s * 1e3:g} ms) must not exceed the '
                          f'delay ({delay_s * 1e3:g} ms): a delay cannot be negative')


def handover_delay_s(delay_s: float, jitter_s: float, seed: int, ap_id: int,
                     handover_id: int) -> float:
    """The backhaul delay of one handover at AP ``ap_id``, seconds (>= 0, deterministic)."""
    if jitter_s <= 0.0:
        return delay_s
    rng = np.random.default_rng([int(seed), int(ap_id), int(handover_id)])
    return max(0.0, delay_s + jitter_s * (2.0 * float(rng.random()) - 1.0))


def commit_step(request_step: int, delay_s: float, step_s: float) -> int:
    """Lockstep: the first step whose sim time is >= the request's sim time + ``delay_s``."""
    return int(request_step) + lag_steps(delay_s, step_s)
