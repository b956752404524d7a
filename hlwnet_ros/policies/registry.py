"""Policy names -> classes, imported lazily so that listing names stays cheap.

Each entry is ``name: ('module:Class', one-line summary)``. A module is imported only when
its class is asked for (:func:`get_policy_class`), so GT's numba and the ATCNN family's
weights load only for the runs that use them. A new policy adds one entry to
:data:`POLICIES`; its summary must equal the class's ``summary`` (a test checks this).
"""

import importlib

from hlwnet_ros.errors import ConfigError

#: name -> ('module:Class', summary)
POLICIES = {
    'sss': ('hlwnet_ros.policies.sss:SssPolicy',
            'signal strength strategy: every UE joins the AP with the highest SINR'),
    'sss-ttt': ('hlwnet_ros.policies.sss_ttt:SssTttPolicy',
                'SSS with the standard handover: switch after the best AP beats the host by '
                'the hysteresis for the time-to-trigger (1 dB, 160 ms)'),
    'gt': ('hlwnet_ros.policies.game_theory:GtPolicy',
           'game-theory load balancing (wang2017load): mutations from SSS towards the best '
           'mean satisfaction over the N_f strongest APs'),
    'atcnn': ('hlwnet_ros.policies.atcnn:AtcnnPolicy',
              'ATCNN: the trained target-condition network decides every UE every '
              '--interval (mirror mapping to 100 slots)'),
    'ms-atcnn': ('hlwnet_ros.policies.ms_atcnn:MsAtcnnPolicy',
                 'MS-ATCNN (paper Alg. 1): per UE, ATCNN picks the host and the MSNN of its '
                 'AP type the next update interval'),
    'atcnn-lr': ('hlwnet_ros.policies.atcnn_lr:AtcnnLrPolicy',
                 "ATCNN@LR: ATCNN hosts, each UE's interval linear in its speed "
                 '(1 m/s -> 2 s, 10 m/s -> 0.01 s)'),
    'rnn-atcnn': ('hlwnet_ros.policies.rnn_atcnn:RnnAtcnnPolicy',
                  "RNN-ATCNN: ATCNN hosts, intervals from one RNN over the UE's last 10 steps"),
}


#: name -> the ``--option`` keys the policy reads (``PolicyContext.options``); a key it
#: does not read is refused (a typo would otherwise be ignored silently). A test checks
#: these against the keys each policy module and the graph's deciders look up.
POLICY_OPTIONS = {
    'sss': (), 'sss-ttt': (), 'gt': (),
    'atcnn': ('atcnn_model',),
    'atcnn-lr': ('atcnn_model',),
    'ms-atcnn': ('atcnn_model', 'msnn_criterion', 'msnn_models'),
    'rnn-atcnn': ('atcnn_model', 'rnn_carry_hidden', 'rnn_model'),
}


def check_options(name: str, options) -> None:
    """Refuse option keys that policy ``name`` does not read.

    Raises:
        ConfigError: an unknown key (the message lists the policy's keys).
    """
    known = POLICY_OPTIONS.get(name, ())
    unknown = sorted(set(options) - set(known))
    if unknown:
        takes = f'its options: {", ".join(known)}' if known else 'it takes none'
        raise ConfigError(f'--option {", ".join(unknown)}: not an option of policy {name!r} '
                          f'({takes})')


def policy_names() -> list:
    """Registered policy names, sorted."""
    return sorted(POLICIES)


def policy_summary(name: str) -> str:
    """The one-line summary of a registered policy (no import)."""
    return _entry(name)[1]


def get_policy_class(name: str):
    """Import and return the :class:`~hlwnet_ros.policies.base.Policy` subclass for ``name``.

    Raises:
        ConfigError: ``name`` is not registered (the message lists the registered names).
    """
    target = _entry(name)[0]
    module_name, class_name = target.split(':')
    return getattr(importlib.import_module(module_name), class_name)


def make_policy(name: str, ctx):
    """Build the policy ``name`` for one run from its :class:`~.base.PolicyContext`."""
    return get_policy_class(name)(ctx)


def _entry(name: str) -> tuple:
    if name not in POLICIES:
        raise ConfigError(f'unknown policy {name!r}; choose from {", ".join(policy_names())}')
    return POLICIES[name]
