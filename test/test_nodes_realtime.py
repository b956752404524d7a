"""Realtime pacing and the emulated backhaul delay without a graph: parsing, seeds, deadlines."""

import argparse
import json
import os
import subprocess
import sys
import threading

import pytest

from hlwnet_ros.cli import run as run_cmd
from hlwnet_ros.errors import ConfigError
from hlwnet_ros.nodes import priority as priority_module
from hlwnet_ros.network.realtime_step import RealtimePacer
from hlwnet_ros.nodes.signalling_delay import (commit_step, handover_delay_s,
                                               parse_signalling_delay)


@pytest.mark.parametrize('text, expected', [
    ('5', (0.005, 0.0)), ('5ms', (0.005, 0.0)), ('0.005s', (0.005, 0.0)),
    ('500us', (0.0005, 0.0)), ('5ms:2ms', (0.005, 0.002)), ('0.1s:20', (0.1, 0.02)),
    ('0', (0.0, 0.0)), (None, (0.0, 0.0)), ('', (0.0, 0.0)), (' 10 ms : 1 ms ', (0.01, 0.001)),
])
def test_signalling_delay_parses_units_and_bare_milliseconds(text, expected):
    delay, jitter = parse_signalling_delay(text)
    assert delay == pytest.approx(expected[0]) and jitter == pytest.approx(expected[1])


@pytest.mark.parametrize('text, message', [
    ('fast', 'is not a duration'), ('5 min', 'is not a duration'), ('-5ms', 'must be >= 0'),
    ('5ms:-1ms', 'must be >= 0'), ('2ms:3ms', 'must not exceed the delay'),
    ('1:2:3', 'expected DELAY[:JITTER]'), ('nan', 'is not a duration'),
    ('100s', 'must be at most'),
])
def test_a_malformed_signalling_delay_is_a_config_error_naming_the_flag(text, message):
    with pytest.raises(ConfigError, match='--signalling-delay') as err:
        parse_signalling_delay(text)
    assert message in str(err.value)


def test_each_handover_draws_its_own_deterministic_jitter():
    """Seeded by (seed, AP, handover id): arrival order cannot change a delay."""
    draws = [handover_delay_s(0.05, 0.01, 7, 3, (2 << 32) | k) for k in range(200)]
    assert draws == [handover_delay_s(0.05, 0.01, 7, 3, (2 << 32) | k) for k in range(200)]
    assert all(0.04 <= d <= 0.06 for d in draws) and len(set(draws)) == 200
    assert draws != [handover_delay_s(0.05, 0.01, 8, 3, (2 << 32) | k) for k in range(200)]
    assert min(draws) < 0.042 and max(draws) > 0.058  # spread over the whole +/- range
    assert handover_delay_s(0.05, 0.0, 7, 3, 1) == 0.05


def test_the_commit_step_is_the_first_step_at_least_the_delay_later():
    assert commit_step(10, 0.0, 0.01) == 10  # no delay: the request's own step
    assert commit_step(10, 0.05, 0.01) == 15
    assert commit_step(10, 0.0501, 0.01) == 16
    assert commit_step(10, 0.001, 0.01) == 11


def test_the_pacer_sets_deadlines_on_the_wall_clock_and_counts_late_steps():
    pacer = RealtimePacer(step_s=0.01, rtf=2.0)
    pacer.start(100.0)
    assert pacer.period_s == 0.005
    assert pacer.begins(4) == pytest.approx(100.02) and pacer.deadline(4) == pytest.approx(
        100.025)
    assert pacer.late_fraction is None
    for n, late in enumerate([False, True, False, True]):
        pacer.record(n, late)
    assert (pacer.late, pacer.served, pacer.late_fraction) == (2, 4, 0.5)
    assert pacer.first_late == [1, 3]


def _args(*argv):
    parser = argparse.ArgumentParser(prog='hlwnet')
    run_cmd.add_parser(parser.add_subparsers())
    return parser.parse_args(['run', '--policy', 'ms-atcnn', *argv])


def test_run_flags_for_realtime_and_the_delay(tmp_path):
    opts = run_cmd.options_from(_args('--mode', 'realtime', '--rtf', '0.5', '--out',
                                      str(tmp_path), '--signalling-delay', '20ms:5ms'))
    assert (opts.mode, opts.rtf) == ('realtime', 0.5)
    assert opts.signalling_delay_s == pytest.approx(0.02)
    assert opts.signalling_jitter_s == pytest.approx(0.005)
    lockstep = run_cmd.options_from(_args('--out', str(tmp_path)))
    assert (lockstep.mode, lockstep.rtf, lockstep.signalling_delay_s) == ('lockstep', 1.0, 0.0)


@pytest.mark.parametrize('argv, message', [
    (['--mode', 'realtime', '--rtf', '0'], r'--rtf must be in \[0.001, 1000\]'),
    (['--mode', 'realtime', '--rtf', '-1'], '--rtf must be'),
    (['--rtf', '2'], '--rtf applies to --mode realtime only'),
    (['--mode', 'realtime', '--runtime-lag', 'measured'], '--runtime-lag measured'),
    (['--signalling-delay', '1ms:2ms'], '--signalling-delay'),
])
def test_bad_realtime_flags_are_config_errors(tmp_path, argv, message):
    with pytest.raises(ConfigError, match=message):
        run_cmd.options_from(_args('--out', str(tmp_path), *argv))


def test_msnn_criterion_flag_reaches_the_policy_options():
    """``hlwnet run --msnn-criterion``: the same option as ``hlwnet simulate``'s."""
    args = _args('--msnn-criterion', 'ji2024')
    assert args.msnn_criterion == 'ji2024'
    assert _args().msnn_criterion is None
    cfg = run_cmd.build_config(args)
    assert cfg.policy_options.get('msnn_criterion') == 'ji2024'
    with pytest.raises(ConfigError, match='msnn'):
        run_cmd.build_config(_args('--msnn-criterion', 'ji2024', '--option',
                                   'msnn_criterion=paper'))


def test_a_composed_process_keeps_the_highest_priority_its_nodes_ask_for(monkeypatch):
    """room_sim's -10, then an AP's -5: the process stays at -10 (every thread set)."""
    from hlwnet_ros.nodes import priority
    calls = []
    monkeypatch.setattr(priority, '_asked', [])
    monkeypatch.setattr(priority.os, 'setpriority', lambda which, who, v: calls.append(v))
    assert priority.set_nice(priority.SIMULATOR_NICE) is None
    assert priority.set_nice(priority.AP_NICE) is None
    threads = len(priority.os.listdir('/proc/self/task'))
    assert calls == [priority.SIMULATOR_NICE] * threads  # the AP's value was not applied


def test_a_refused_priority_is_reported_not_raised(monkeypatch):
    """Without the privilege the error text comes back (room_sim logs it and goes on)."""
    from hlwnet_ros.nodes import priority

    def refuse(which, who, value):
        raise PermissionError('Permission denied')
    monkeypatch.setattr(priority, '_asked', [])
    monkeypatch.setattr(priority.os, 'setpriority', refuse)
    assert 'Permission denied' in priority.set_nice(priority.SIMULATOR_NICE)


def _refuse(*args):
    raise PermissionError('Operation not permitted')


def test_call_boost_raises_the_signalling_threads_while_busy_and_restores_them(monkeypatch):
    """SCHED_FIFO at the call priority for each thread, once; SCHED_OTHER after."""
    from hlwnet_ros.nodes import priority
    calls = []
    monkeypatch.setattr(priority, '_asked', [])
    monkeypatch.setattr(priority.os, 'sched_setscheduler',
                        lambda tid, policy, param: calls.append((policy,
                                                                 param.sched_priority)))
    boost = priority.CallBoost()
    n = len(priority.signalling_threads())
    boost.set(True)
    boost.set(True)  # already up: nothing more
    fifo = priority.os.SCHED_FIFO | priority.os.SCHED_RESET_ON_FORK
    assert calls == [(fifo, priority.CALL_FIFO_PRIORITY)] * n
    boost.set(False)
    assert calls[n:] == [(priority.os.SCHED_OTHER, 0)] * n and boost.error is None


def test_call_boost_leaves_a_composed_process_alone(monkeypatch):
    """Nodes of this process asked for nice values (room_sim, APs): the boost does nothing."""
    from hlwnet_ros.nodes import priority
    monkeypatch.setattr(priority, '_asked', [priority.SIMULATOR_NICE, priority.AP_NICE])
    monkeypatch.setattr(priority.os, 'sched_setscheduler', _refuse)
    assert not priority.alone()
    boost = priority.CallBoost()
    boost.set(True)
    assert boost.error is None  # never tried


def test_a_refused_boost_is_given_up_not_raised(monkeypatch):
    """Without the privilege the boost keeps the error and stops trying."""
    from hlwnet_ros.nodes import priority
    tries = []

    def refuse(*args):
        tries.append(args)
        _refuse()
    monkeypatch.setattr(priority, '_asked', [])
    monkeypatch.setattr(priority.os, 'sched_setscheduler', refuse)
    boost = priority.CallBoost()
    boost.set(True)
    assert 'not permitted' in boost.error and len(tries) == 1
    boost.set(False)
    boost.set(True)
    assert len(tries) == 1


def test_signalling_threads_are_the_main_thread_and_the_dds_receive_thread(mw):
    """With a node made, DDS's receive thread exists and is found by its name."""
    node = mw.Node('probe', argv=[])
    tids = priority_module.signalling_threads()
    assert tids[0] == os.getpid()
    if mw.__name__.endswith('cyclone_backend'):
        names = [open(f'/proc/self/task/{t}/comm').read().strip() for t in tids[1:]]
        assert names and all(n.startswith('recv') for n in names), names
    node.destroy_node()


def test_set_fifo_changes_a_threads_policy_and_back():
    """On a real thread: SCHED_FIFO, then SCHED_OTHER again (skips without the privilege)."""
    priority = priority_module
    release, started = threading.Event(), threading.Event()
    tid = []

    def park():
        tid.append(threading.get_native_id())
        started.set()
        release.wait(10.0)
    thread = threading.Thread(target=park)
    thread.start()
    try:
        started.wait(5.0)
        error = priority.set_fifo(tid, priority.AP_FIFO_PRIORITY)
        if error:
            pytest.skip(f'SCHED_FIFO not allowed here: {error}')
        policy = os.sched_getscheduler(tid[0])
        assert policy & ~os.SCHED_RESET_ON_FORK == os.SCHED_FIFO
        assert policy & os.SCHED_RESET_ON_FORK  # what it starts runs normally
        assert os.sched_getparam(tid[0]).sched_priority == priority.AP_FIFO_PRIORITY
        assert priority.set_fifo(tid, 0) is None
        assert os.sched_getscheduler(tid[0]) == os.SCHED_OTHER
    finally:
        release.set()
        thread.join()


NEWEST_ONLY = r'''
import json
from hlwnet_ros.middleware import cyclone_backend as mw
from hlwnet_ros.nodes import priority, topics
fifo = []  # no real priorities: what the AP asks for is recorded
priority.set_nice = lambda value: None
priority.set_fifo = lambda tids, prio: fifo.append(prio)
from hlwnet_ros.nodes.access_point import AccessPoint
ap = AccessPoint(['--ros-args', '-p', 'ap_id:=0', '-p', 'mode:=realtime'])
sim = mw.Node('room_sim', argv=[])
step_done = mw.get_message_type(topics.TYPES[topics.UES_DONE])
everything = []
sim.create_subscription(step_done, topics.UES_DONE, everything.append,
                        topics.QOS[topics.UES_DONE])
pub = sim.create_publisher(step_done, topics.UES_DONE, topics.QOS[topics.UES_DONE])
matched = sim.wait_for(lambda: pub.get_subscription_count() == 2, 10.0)
for step in range(5):
    pub.publish(step_done(step=step, role=step_done.ROLE_SIMULATOR))
arrived = sim.wait_for(lambda: len(everything) == 5, 5.0)
print(json.dumps({'matched': matched, 'arrived': arrived,
                  'delivered': ap.deliver_pending(ap._ues_done_sub), 'told': ap._told,
                  'fifo': fifo, 'want_fifo': priority.AP_FIFO_PRIORITY}))
mw.shutdown()
'''


def test_a_realtime_ap_reads_only_the_newest_step_announcement(domain):
    """Five announcements slept through: a realtime AP decodes one (the newest), not five.

    It reads them at an admission or a release, inside the handover legs being timed; a
    reader with the topic's own keep-all QoS would have all five waiting. The Cyclone
    backend's readers can hold samples without waking the loop (rclpy's executor takes
    every sample as it comes), so this runs on Cyclone DDS, in a process of its own (a
    node module binds its backend when it is first imported).
    """
    env = dict(os.environ, HLWNET_MIDDLEWARE='cyclonedds')
    done = subprocess.run([sys.executable, '-c', NEWEST_ONLY], env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert got['matched'] and got['arrived']
    assert got['delivered'] == 1
    assert got['told'] == 4 and got['fifo'] == [got['want_fifo']]  # run begun
