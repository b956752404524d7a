"""``--ros-args``, parameter values and params files are parsed as ROS 2 (rcl) parses them."""

import subprocess
import sys
import textwrap

import pytest

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.middleware import params as P
from hlwnet_ros.middleware.log import parse_level
from hlwnet_ros.middleware.names import resolve
from hlwnet_ros.middleware.param_store import ParameterStore
from hlwnet_ros.middleware.ros_args import parse_ros_args, remove_ros_args
from hlwnet_ros.middleware.testing import domain_for


def test_sections_flags_and_remaining_arguments():
    """ROS sections end at --; everything else is left for the program, in order."""
    args = parse_ros_args(['--policy', 'gt', '--ros-args', '-p', 'ue_id:=3', '--params-file',
                           'a.yaml', '-r', '__node:=ue_3', '-r', '__ns:=/ues', '--log-level',
                           'debug', '--', '--speed', '2', '--ros-args', '--param', 'x:=1.5',
                           '-r', 'chatter:=/talk', '--log-level', 'ue_3:=warn', '-e', '/e',
                           '--disable-rosout-logs'])
    assert args.remaining == ['--policy', 'gt', '--speed', '2']
    assert args.sources == [('param', None, 'ue_id', '3'), ('file', 'a.yaml'),
                            ('param', None, 'x', '1.5')]
    assert args.node_name('ue_agent') == 'ue_3'
    assert args.namespace('ue_agent', '') == '/ues'
    assert args.remaps == [(None, 'chatter', '/talk')]
    assert args.log_levels == {'': 'debug', 'ue_3': 'warn'}
    assert remove_ros_args(['a', '--ros-args', '-p', 'k:=v', '--', 'b']) == ['a', 'b']


def test_node_prefixed_rules_apply_to_that_node_only():
    """``-p node:name:=v`` and ``-r node:__node:=x`` target one node."""
    args = parse_ros_args(['--ros-args', '-r', 'talker:__node:=speaker', '-p', 'other:k:=1'])
    assert args.node_name('talker') == 'speaker'
    assert args.node_name('listener') == 'listener'
    store = ParameterStore('/listener', args)
    assert store.declare('k', 0).value == 0
    assert ParameterStore('/other', args).declare('k', 0).value == 1


@pytest.mark.parametrize('argv, match', [
    (['--ros-args', '--bogus'], 'unknown ROS argument'),
    (['--ros-args', '-p'], 'needs a value'),
    (['--ros-args', '-p', 'novalue'], 'name:=value'),
    (['--ros-args', '-r', 'a:='], 'non-empty target'),
])
def test_malformed_ros_args_are_config_errors(argv, match):
    """Arguments rcl rejects are ConfigErrors naming the flag."""
    with pytest.raises(ConfigError, match=match):
        parse_ros_args(argv)


@pytest.mark.parametrize('text, value', [
    ('true', True), ('True', True), ('yes', True), ('on', True), ('Y', True),
    ('false', False), ('OFF', False), ('n', False),
    ('3', 3), ('-7', -7), ('0x10', 16), ('010', 8), ('0', 0),
    ('1.5', 1.5), ('1e3', 1000.0), ('-2.5e-3', -0.0025), ('.inf', float('inf')),
    ('-.inf', float('-inf')), ('99999999999999999999', 1e20),
    ("'1'", '1'), ('"true"', 'true'), ('!!str 5', '5'), ('hello', 'hello'), ('abc', 'abc'),
    ('1_000', '1_000'), ('', ''),
    ('[1, 2, 3]', [1, 2, 3]), ('[1.5, 2.0]', [1.5, 2.0]), ('[a, b]', ['a', 'b']),
    ('[true, false]', [True, False]), ('[]', []),
])
def test_values_are_typed_like_rcl(text, value):
    """rcl_yaml_param_parser typing: bool words, strtol(.., 0) ints, strtod doubles."""
    assert P.parse_value(text) == value
    assert type(P.parse_value(text)) is type(value)


def test_nan_and_mixed_arrays():
    """.nan is a double; arrays must hold one type; mappings are not values."""
    assert P.parse_value('.nan') != P.parse_value('.nan')  # NaN
    with pytest.raises(ConfigError, match='one type'):
        P.parse_value('[1, a]')
    with pytest.raises(ConfigError, match='one type'):
        P.parse_value('[1, 2.5]')
    with pytest.raises(ConfigError, match='mapping'):
        P.parse_value('{a: 1}')


def write(tmp_path, name, text):
    """Write ``text`` (dedented) to ``tmp_path / name``."""
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def test_params_file_wildcards_nesting_and_precedence(tmp_path):
    """``/**`` for all, exact and ``*`` keys per node, dotted groups, later sources win."""
    first = write(tmp_path, 'a.yaml', """\
        /**:
          ros__parameters:
            use_sim_time: true
            speed: 2
            policy: {name: gt, interval_s: 0.5}
        /ap_*:
          ros__parameters:
            speed: 4
        /aps:
          ap_3:
            ros__parameters:
              ap_id: 3
        """)
    second = write(tmp_path, 'b.yaml', """\
        ue_7:
          ros__parameters:
            speed: 9
        """)
    args = parse_ros_args(['--ros-args', '--params-file', first, '-p', 'speed:=5',
                           '--params-file', second])
    ue = ParameterStore('/ue_7', args)
    assert ue.declare('use_sim_time', False).value is True
    assert ue.declare('speed', 1.0).value == 9.0  # b.yaml came last
    assert ue.declare('policy.name', '').value == 'gt'
    assert ue.declare('policy.interval_s', 1.0).value == 0.5
    ap = ParameterStore('/ap_3', args)
    assert ap.declare('speed', 0).value == 5  # -p came after a.yaml's /ap_* entry
    assert ParameterStore('/aps/ap_3', args).declare('ap_id', 0).value == 3
    assert ParameterStore('/ap_3', args).declare('ap_id', 0).value == 0


@pytest.mark.parametrize('key, fqn, hit', [
    ('/**', '/a', True), ('/**', '/ns/a', True), ('/*', '/a', True), ('/*', '/ns/a', False),
    ('/ns/*', '/ns/a', True), ('ap_*', '/ap_12', True), ('ap_*', '/ue_1', False),
    ('/**/ap_3', '/x/y/ap_3', True), ('/**/ap_3', '/ap_3', True), ('a', '/a', True),
])
def test_node_key_matching(key, fqn, hit):
    """Params-file node keys match fully qualified node names with * and ** wildcards."""
    assert P.node_key_matches(key, fqn) is hit


@pytest.mark.parametrize('text, match', [
    ('- a\n- b\n', 'top level'),
    ('/**:\n  speed: 3\n', 'ros__parameters'),
    ('/**:\n  ros__parameters: 3\n', 'must be a mapping'),
    ('/**: [unclosed\n', 'not valid YAML'),
])
def test_malformed_params_files(tmp_path, text, match):
    """A params file that is not in the ROS layout fails with the file's name."""
    path = write(tmp_path, 'bad.yaml', text)
    with pytest.raises(ConfigError, match=match):
        P.load_params_file(path)


def test_missing_params_file(tmp_path):
    """A missing file is a ConfigError naming it."""
    with pytest.raises(ConfigError, match='nope.yaml'):
        ParameterStore('/n', parse_ros_args(['--ros-args', '--params-file',
                                             str(tmp_path / 'nope.yaml')]))


def test_declared_types_and_validators():
    """Types come from defaults (int accepted for float); validators name the problem."""
    args = parse_ros_args(['--ros-args', '-p', 'rate:=3', '-p', 'ue_id:=150', '-p',
                           'name:=x', '-p', 'count:=2.5', '-p', 'ids:=[1, 2]',
                           '-p', 'typo_param:=1'])
    store = ParameterStore('/ue_agent', args)
    rate = store.declare('rate', 1.0)
    assert rate.value == 3.0 and isinstance(rate.value, float) and 'rate:=3' in rate.source
    assert store.declare('ids', [0]).value == [1, 2]
    with pytest.raises(ConfigError, match=r"'ue_id' of node /ue_agent = 150 .* must be in "
                                          r'\[0, 100\)'):
        store.declare('ue_id', 0,
                      validator=lambda v: None if 0 <= v < 100 else 'must be in [0, 100)')
    with pytest.raises(ConfigError, match="'count' .* must be an integer; got 2.5 from "
                                          '--ros-args -p count:=2.5'):
        store.declare('count', 1)
    with pytest.raises(ConfigError, match='rejected by the validator'):
        store.declare('name', 'y', validator=lambda v: v == 'y')
    assert store.unused_overrides() == ['typo_param']
    with pytest.raises(ConfigError, match='declared twice'):
        store.declare('rate', 1.0)
    with pytest.raises(ConfigError, match='invalid parameter name'):
        store.declare('1bad', 1)
    assert store.set('rate', 4).value == 4.0
    with pytest.raises(ConfigError, match='must be a number'):
        store.set('rate', 'fast')


def test_programmatic_overrides_apply_last():
    """``parameter_overrides`` beat the command line."""
    store = ParameterStore('/n', parse_ros_args(['--ros-args', '-p', 'k:=1']), {'k': 7})
    assert store.declare('k', 0).value == 7


@pytest.mark.parametrize('text, level', [('debug', 10), ('INFO', 20), ('warn', 30),
                                         ('Warning', 30), ('error', 40), ('FATAL', 50)])
def test_log_levels(text, level):
    """--log-level takes rcutils' level names in any case."""
    assert parse_level(text) == level


def test_bad_log_level():
    """An unknown level lists the allowed ones."""
    with pytest.raises(ConfigError, match='debug, info, warn, error, fatal'):
        parse_level('loud')


@pytest.mark.parametrize('name, ns, node, remaps, expected', [
    ('chatter', '/', 'n', (), '/chatter'), ('chatter', '/ues', 'n', (), '/ues/chatter'),
    ('~/state', '/', 'ap_3', (), '/ap_3/state'), ('/abs', '/ns', 'n', (), '/abs'),
    ('chatter', '/', 'n', ((None, 'chatter', '/talk'),), '/talk'),
    ('chatter', '/', 'n', (('other', 'chatter', '/talk'),), '/chatter'),
])
def test_name_resolution(name, ns, node, remaps, expected):
    """Relative, private (~) and remapped names resolve as in rcl."""
    assert resolve(name, ns, node, remaps) == expected


@pytest.mark.parametrize('bad', ['', 'a//b', '/a/', '/1abc', 'a b'])
def test_invalid_names(bad):
    """Names rcl would reject are ConfigErrors."""
    with pytest.raises(ConfigError):
        resolve(bad)


def run_echo(request, repo_root, *ros_args):
    """Run the echo node with ``ros_args`` on the test's own domain; return the process."""
    env = {'ROS_DOMAIN_ID': str(domain_for(request.node.name)),
           'HLWNET_MIDDLEWARE': 'cyclonedds'}
    return subprocess.run([sys.executable, '-m', 'hlwnet_ros.middleware.echo_node',
                           '--ros-args', *ros_args], capture_output=True, text=True,
                          timeout=60, env=env, cwd=str(repo_root))


@pytest.mark.parametrize('flag, message', [
    ('max_echoes:=-1', "parameter 'max_echoes' of node /hlwnet_echo = -1 (from --ros-args -p "
                       'max_echoes:=-1) is invalid: must be >= 0'),
    ('lifetime_s:=soon', "parameter 'lifetime_s' of node /hlwnet_echo must be a number; got "
                         "'soon'"),
])
def test_node_with_bad_parameter_exits_2_with_a_clear_message(request, repo_root, flag,
                                                              message):
    """A node given a bad parameter prints one clear line (no traceback) and exits 2."""
    done = run_echo(request, repo_root, '-p', flag)
    assert done.returncode == 2
    assert message in done.stderr
    assert 'Traceback' not in done.stderr


def test_node_with_good_parameters_runs_and_exits_0(request, repo_root):
    """The same node with valid parameters runs for its lifetime and exits 0."""
    done = run_echo(request, repo_root, '-p', 'lifetime_s:=0.3', '--log-level', 'warn')
    assert done.returncode == 0, done.stderr
    assert '[INFO]' not in done.stderr  # --log-level warn silenced the start-up line


def test_logger_levels_once_and_throttle():
    """Console lines look like rcutils'; once/throttle_duration_sec limit per call site."""
    import io

    from hlwnet_ros.middleware.log import Logger, level_for
    out = io.StringIO()
    log = Logger('ap_3', level_for('ap_3', {'': 'info', 'ap_3': 'warn'}), stream=out)
    assert log.info('hidden') is False
    assert log.warn('shown') is True
    printed = [log.error('again', once=True) for _ in range(3)]
    throttled = [log.warn('tick', throttle_duration_sec=60.0) for _ in range(3)]
    assert printed == [True, False, False] and throttled == [True, False, False]
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and lines[0].startswith('[WARN] [')
    assert lines[0].endswith('] [ap_3]: shown')
    assert log.get_child('admit').name == 'ap_3.admit'
