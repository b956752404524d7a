"""The policy registry and ``hlwnet policies``."""

import argparse
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from hlwnet_ros.cli import policies as policies_cli
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.policies import registry
from hlwnet_ros.policies.base import Policy, PolicyContext
from hlwnet_ros.scenario import PRESETS

EXPECTED = {'sss': 'network', 'sss-ttt': 'user', 'gt': 'network'}


def test_names_include_the_baselines():
    names = registry.policy_names()
    assert names == sorted(names)
    assert set(EXPECTED) <= set(names)


@pytest.mark.parametrize('name, schedule', sorted(EXPECTED.items()))
def test_class_metadata_matches_the_registry(name, schedule):
    cls = registry.get_policy_class(name)
    assert issubclass(cls, Policy)
    assert cls.name == name and cls.schedule == schedule
    assert cls.summary == registry.policy_summary(name)


@pytest.mark.parametrize('name', registry.policy_names())
def test_every_entry_names_its_class(name):
    cls = registry.get_policy_class(name)
    assert issubclass(cls, Policy)
    assert cls.name == name and cls.schedule in ('network', 'user')
    assert cls.summary == registry.policy_summary(name)


@pytest.mark.parametrize('name', sorted(EXPECTED))
def test_make_policy_builds_an_instance(name):
    ctx = PolicyContext(scenario=PRESETS['ji2024'], n_ues=4, rng=np.random.default_rng(0))
    policy = registry.make_policy(name, ctx)
    assert isinstance(policy, registry.get_policy_class(name))
    assert policy.scenario is ctx.scenario and policy.rng is ctx.rng


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(ConfigError) as info:
        registry.get_policy_class('round-robin')
    assert 'round-robin' in str(info.value)
    for name in EXPECTED:
        assert name in str(info.value)
    assert info.value.exit_code == 2


def test_registry_does_not_import_policy_modules():
    code = ('import sys; import hlwnet_ros.policies.registry as r; r.policy_names(); '
            'print(any(m.endswith(("game_theory", "sss_ttt")) for m in sys.modules)); '
            'print("numba" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, cwd=str(Path(__file__).parents[1]))
    assert out.stdout.split() == ['False', 'False']


def test_cli_lists_every_policy_with_its_schedule(capsys):
    parser = argparse.ArgumentParser()
    policies_cli.add_parser(parser.add_subparsers())
    args = parser.parse_args(['policies'])
    assert args.func(args) == 0
    lines = capsys.readouterr().out.splitlines()
    starts = {line.split()[0]: line for line in lines if not line.startswith(' ')}
    assert set(starts) == set(registry.policy_names())
    assert 'network: needs --interval' in starts['gt']
    assert 'user: schedule-driven' in starts['sss-ttt']
    assert 'signal strength' in starts['sss']
