"""A node given a bad parameter exits at once with exit code 2 and a message naming it."""

import importlib
import os
import subprocess
import sys

import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware.testing import isolate


@pytest.fixture
def domain(monkeypatch, request):
    """Give the test its own DDS domain: a node creates its participant before it checks."""
    isolate(monkeypatch, request.node.name)
    yield
    from hlwnet_ros.middleware import cyclone_backend
    cyclone_backend.shutdown()


CASES = [
    ('access_point', 'AccessPoint', ['-p', 'ap_id:=99'],
     'parameter ap_id = 99 is not a valid AP index: it must be in [0, 16]'),
    ('ue_agent', 'UeAgent', ['-p', 'ue_id:=3', '-p', 'n_ues:=2'],
     'parameter ue_id = 3 is not a valid UE index: it must be in [0, 1]'),
    ('ue_agent', 'UeAgent', ['-p', 'ue_id:=one'],
     "parameter 'ue_id' of node /ue_agent must be an integer; got 'one'"),
    ('room_sim', 'RoomSim', ['-p', 'policy:=best'], "parameter 'policy' of node /room_sim"),
    ('room_sim', 'RoomSim', ['-p', 'speed_mps:=9.0'], 'must be in (0, 5]'),
    ('lb_controller', 'LbController', ['-p', 'policy:=ms-atcnn'],
     'is user-centric; the UE agents decide it'),
    ('ue_agent', 'UeAgent', ['-p', 'ue_id:=0', '-p', 'policy:=sss'],
     'needs an update interval > 0 s'),
    ('metrics_recorder', 'MetricsRecorder', ['-p', 'scenario:=nowhere'],
     "unknown scenario 'nowhere'"),
    ('room_sim', 'RoomSim', ['-p', 'signalling_delay_s:=0.001', '-p',
                             'signalling_jitter_s:=0.002'], 'must not exceed the delay'),
    ('ue_agent', 'UeAgent', ['-p', 'ue_id:=0', '-p', 'mode:=fast'],
     'must be one of lockstep, realtime'),
    ('room_sim', 'RoomSim', ['-p', 'mode:=realtime', '-p', 'runtime_lag:=measured'],
     'in realtime mode the runtime delays a decision for real'),
    ('room_sim', 'RoomSim', ['-p', 'mode:=realtime', '-p', 'use_sim_time:=true'],
     'room_sim paces the steps by the wall clock'),
    ('access_point', 'AccessPoint', ['-p', 'ap_id:=0', '-p', 'mode:=realtime', '-p',
                                     'rtf:=0.0'], "parameter 'rtf'"),
]


@pytest.mark.parametrize('module, cls, args, message', CASES)
def test_a_bad_parameter_is_a_config_error_naming_it(domain, module, cls, args, message):
    node_class = getattr(importlib.import_module(f'hlwnet_ros.nodes.{module}'), cls)
    with pytest.raises(ConfigError) as err:
        node_class(['--ros-args'] + args)
    assert message in str(err.value)


def test_the_executable_exits_2_and_prints_the_message(domain):
    """``ros2 run hlwnet_ros access_point ... -p ap_id:=99``: one line, exit 2."""
    out = subprocess.run([sys.executable, '-m', 'hlwnet_ros.nodes.access_point', '--ros-args',
                          '-p', 'ap_id:=99'], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ))
    assert out.returncode == 2
    assert 'access_point: error: parameter ap_id = 99 is not a valid AP index' in out.stderr
    assert 'Traceback' not in out.stderr
