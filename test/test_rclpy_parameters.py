"""A running hlwnet node's parameters, read by plain rclpy code through ROS's own services.

The node is an access point started as a user would (``python -m
hlwnet_ros.nodes.access_point --ros-args ...``) on the rclpy backend. The client is a
plain rclpy script, written with only rclpy and rcl_interfaces, that calls the node's
``/<node>/list_parameters``, ``describe_parameters``, ``get_parameters`` and
``set_parameters`` services, as ``ros2 param`` does: what comes back must be what the node
declared (descriptions, static types, ranges, read-only).
"""

import os
import subprocess
import sys
import time

import pytest

from hlwnet_ros.engine.run_config import MAX_UES
from hlwnet_ros.middleware import backend, ros_env

pytestmark = pytest.mark.skipif(not backend.rclpy_available(),
                                reason='the ROS 2 Jazzy wheels and hlwnet_msgs are not built '
                                       '(make venv)')

CLIENT = r'''
import json
import sys

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import (DescribeParameters, GetParameters, ListParameters,
                                SetParameters)

target, names = sys.argv[1], sys.argv[2].split(',')
rclpy.init()
node = rclpy.create_node('param_probe')


def call(srv_type, service, request):
    client = node.create_client(srv_type, f'{target}/{service}')
    if not client.wait_for_service(timeout_sec=60.0):
        raise SystemExit(f'no service {target}/{service}')
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
    if future.result() is None:
        raise SystemExit(f'no reply from {target}/{service}')
    return future.result()


listed = call(ListParameters, 'list_parameters', ListParameters.Request()).result.names
described = call(DescribeParameters, 'describe_parameters',
                 DescribeParameters.Request(names=names)).descriptors
values = call(GetParameters, 'get_parameters', GetParameters.Request(names=names)).values
set_n_ues = call(SetParameters, 'set_parameters', SetParameters.Request(parameters=[
    Parameter(name='n_ues', value=ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                 integer_value=5))])).results[0]
out = {'listed': list(listed), 'set_n_ues': [set_n_ues.successful, set_n_ues.reason]}
for name, d, v in zip(names, described, values):
    value = {1: v.bool_value, 2: v.integer_value, 3: v.double_value,
             4: v.string_value}.get(v.type)
    out[name] = {'name': d.name, 'type': d.type, 'value_type': v.type, 'value': value,
                 'description': d.description, 'read_only': d.read_only,
                 'dynamic_typing': d.dynamic_typing,
                 'constraints': d.additional_constraints,
                 'integer_range': [[r.from_value, r.to_value, r.step] for r in d.integer_range],
                 'floating_point_range': [[r.from_value, r.to_value, r.step]
                                          for r in d.floating_point_range]}
print(json.dumps(out))
node.destroy_node()
rclpy.shutdown()
'''

NAMES = ['ap_id', 'n_ues', 'speed_mps', 'duration_s', 'policy', 'mode', 'step_timeout_s',
         'expect_recorder', 'use_sim_time']


def test_describe_and_get_parameters_from_a_plain_rclpy_client(monkeypatch, tmp_path):
    """``ros2 param describe`` / ``get`` / ``set`` semantics against a live access point."""
    import json

    from hlwnet_ros.middleware.testing import isolate
    isolate(monkeypatch, 'test_rclpy_parameters')
    env = ros_env.process_environment(dict(os.environ, HLWNET_MIDDLEWARE='rclpy'))
    log = open(tmp_path / 'ap.log', 'w')
    ap = subprocess.Popen([sys.executable, '-m', 'hlwnet_ros.nodes.access_point', '--ros-args',
                           '-r', '__node:=ap_3', '-p', 'ap_id:=3', '-p', 'n_ues:=4',
                           '-p', 'duration_s:=2', '-p', 'use_sim_time:=true'],
                          stdout=log, stderr=subprocess.STDOUT, env=env)
    try:
        result = subprocess.run([sys.executable, '-c', CLIENT, '/ap_3', ','.join(NAMES)],
                                capture_output=True, text=True, timeout=180, env=env)
        assert ap.poll() is None, (tmp_path / 'ap.log').read_text()[-3000:]
        assert result.returncode == 0, result.stderr[-3000:]
        got = json.loads(result.stdout.strip().splitlines()[-1])
    finally:
        ap.terminate()
        try:
            ap.wait(timeout=20)
        except subprocess.TimeoutExpired:
            ap.kill()
            ap.wait()
        log.close()
        time.sleep(0.2)
    assert set(NAMES) <= set(got['listed'])
    ap_id, n_ues, speed, duration = (got[k] for k in ('ap_id', 'n_ues', 'speed_mps',
                                                      'duration_s'))
    # static types (2 integer, 3 double, 4 string, 1 bool), not dynamic typing
    assert (ap_id['type'], ap_id['value_type'], ap_id['value']) == (2, 2, 3)
    assert ap_id['description'].startswith('index of this AP')
    assert not ap_id['dynamic_typing'] and ap_id['read_only']
    # -p n_ues:=4; validator in_range(1, MAX_UES) -> an integer range
    assert n_ues['value'] == 4 and n_ues['type'] == 2
    assert n_ues['description'].startswith('number of UEs')
    assert n_ues["integer_range"] == [[1, MAX_UES, 1]]
    # (0, 5] m/s: a closed floating point range, the open end in the constraints
    assert speed['type'] == 3 and speed['floating_point_range'] == [[0.0, 5.0, 0.0]]
    assert speed['constraints'] == 'must be in (0, 5]'
    # -p duration_s:=2 (an integer) is accepted for a double parameter, typed as declared
    assert duration['type'] == 3 and duration['value_type'] == 3 and duration['value'] == 2.0
    assert got['policy']['type'] == 4 and got['policy']['value'] == 'ms-atcnn'
    assert got['mode']['constraints'] == 'must be one of lockstep, realtime'
    assert got['step_timeout_s']['constraints'] == 'must be > 0'
    assert got['step_timeout_s']['floating_point_range'] == []
    assert got['expect_recorder']['type'] == 1 and got['expect_recorder']['value'] is True
    # rclpy's own use_sim_time: not read-only, set from the command line
    assert got['use_sim_time']['value'] is True and not got['use_sim_time']['read_only']
    # the node reads its parameters once: setting one at run time is refused
    assert got['set_n_ues'][0] is False and 'read-only' in got['set_n_ues'][1]
