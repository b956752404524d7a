"""The checks in front of every graph node's callbacks, the domain guard, replay restamping.

Pure functions on this package's message classes (no DDS participant).
"""

import socket

from hlwnet_ros.graph import domain_guard
from hlwnet_ros.middleware.msg_types import registry
from hlwnet_ros.middleware.validation import message_validator
from hlwnet_ros.nodes.conversions import raw_run_id, raw_seq, raw_step
from hlwnet_ros.nodes.sender_checks import SenderChecks

RUN = 0x1234_5678_9ABC


def _cls(name):
    return registry().message_class(f'hlwnet_msgs/msg/{name}')


def _done(seq, step, ue=0, run_id=RUN):
    return _cls('StepDone')(seq=seq, run_id=run_id, step=step, role=1, entity_id=ue)


def test_another_run_a_replay_and_an_old_step_are_dropped_by_reason():
    """Run id first, then seq per sender, then the step; each drop counted by its reason."""
    checks = SenderChecks(RUN, n_steps=100)
    check = checks.validator('/hlwnet/step_done')
    verdicts = [check(m) for m in (
        _done(1, 0), _done(2, 1), _done(1, 0, ue=1),  # two senders, each in order
        _done(2, 1),                                  # replayed
        _done(9, 0),                                  # new seq, but below its last step
        _done(3, 2, run_id=RUN + 1),                  # another run
        _done(4, 100),                                # past the run
        _done(5, 2))]                                 # in order again
    accepted = [v is None for v in verdicts]
    assert accepted == [True, True, True, False, False, False, False, True]
    assert checks.report()['by_reason'] == {'run_id': 1, 'malformed': 0, 'writer': 0, 'seq': 1,
                                            'step': 2}
    assert checks.report()['by_topic'] == {'/hlwnet/step_done': 4}


def test_the_step_window_and_the_malformed_check():
    """Lockstep: only the node's step (or the next); a malformed sample never sets the seq."""
    step = [5]
    checks = SenderChecks(RUN, n_steps=100, step_window=lambda topic: (step[0], step[0] + 1))
    cs = _cls('ChannelState')
    check = checks.validator('/ue_0/channel_state', message_validator(n_ues=3, n_aps=2))

    def sample(seq, n, sinr=(1.0, 2.0)):
        return cs(seq=seq, run_id=RUN, step=n, ue_id=0, n_aps=2, sinr_db=list(sinr),
                  capacity_mbps=[1.0, 1.0])
    assert check(sample(1, 4)).startswith('step')
    assert check(sample(50, 5, sinr=(float('nan'), 1.0))).startswith('malformed')
    assert check(sample(2, 6)) is None and check(sample(3, 6)) is None
    step[0] = 7
    assert check(sample(4, 7)) is None
    assert checks.dropped == {'step': 1, 'malformed': 1}


def test_raw_samples_are_checked_from_their_bytes():
    """A raw subscription (the recorder's bag) gets the same checks from fixed offsets."""
    checks = SenderChecks(RUN, n_steps=100)
    accept = checks.raw_filter('/hlwnet/step_done', 'hlwnet_msgs/msg/StepDone')
    first, other_run = _done(7, 3, ue=2).serialize(), _done(8, 4, run_id=5).serialize()
    assert (raw_seq(first), raw_run_id(first), raw_step(first)) == (7, RUN, 3)
    assert accept(first) and not accept(first) and not accept(other_run)
    assert accept(_done(7, 3, ue=1).serialize())  # another sender: its own seq
    assert not accept(first[:10])
    assert checks.dropped == {'seq': 1, 'run_id': 1, 'malformed': 1}
    assert checks.raw_filter('/clock', 'rosgraph_msgs/msg/Clock') is None  # nothing to check


def test_replay_restamps_only_the_run_id():
    """Every byte but the 8 of ``run_id`` stays the bag's."""
    from hlwnet_ros.bags.restamp import restampers
    data = _done(3, 2).serialize()
    restamp = restampers(registry(), {'/hlwnet/step_done': 'hlwnet_msgs/msg/StepDone',
                                      '/clock': 'rosgraph_msgs/msg/Clock'}, 99)
    assert set(restamp) == {'/hlwnet/step_done'}
    out = restamp['/hlwnet/step_done'](data)
    assert raw_run_id(out) == 99 and out[:12] == data[:12] and out[20:] == data[20:]
    assert _cls('StepDone').deserialize(out).step == 2


def test_a_domain_with_a_participant_port_taken_is_in_use():
    """The RTPS port formula says whether anyone is on a domain; auto skips such domains."""
    free = domain_guard.free_domain(range(150, 232))
    assert not domain_guard.domain_in_use(free)
    port = (domain_guard.PORT_BASE + domain_guard.DOMAIN_GAIN * free
            + domain_guard.DISCOVERY_OFFSET + domain_guard.PARTICIPANT_GAIN * 3)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(('', port))  # what a DDS participant with index 3 holds
        assert domain_guard.domain_in_use(free)
        assert domain_guard.free_domain(range(free, 232)) != free
    finally:
        sock.close()


def test_each_sender_has_its_node_and_only_its_writers_are_taken():
    """Cyclone: a sample about UE k only from ue_k's writers (or a declared writer's)."""
    from hlwnet_ros.nodes.sender_checks import expected_writer
    assert expected_writer('/hlwnet/ue_feedback', 'UeFeedback', (3,)) == 'ue_3'
    assert expected_writer('/hlwnet/step_done', 'StepDone', (1, 2)) == 'ue_2'
    assert expected_writer('/hlwnet/step_done', 'StepDone', (3, 0)) == 'lb_controller'
    assert expected_writer('/hlwnet/ues_done', 'StepDone', (5, 0)) == 'room_sim'
    assert expected_writer('/ue_4/channel_state', 'ChannelState', ()) == 'room_sim'
    assert expected_writer('/ap_16/state', 'ApState', ()) == 'ap_16'
    assert expected_writer('/hlwnet/host_assignment', 'HostAssignment', ()) == 'lb_controller'
    assert expected_writer('/hlwnet_doctor/ping_1', 'Ping', ()) is None  # not the graph's
    checks = SenderChecks(RUN, n_steps=100, allowed_writers=('hlwnet_replay',))
    writer = []
    check = checks.validator('/hlwnet/step_done', writer=lambda: writer[-1])
    verdicts = []
    for node, msg in ((('ue_1', '/'), _done(50, 0)),     # ue_0's sample from ue_1: dropped
                      (None, _done(60, 0)),             # a writer no node announced
                      (('ue_0', '/ns'), _done(70, 0)),  # another namespace
                      (('ue_0', '/'), _done(1, 0)),     # its own: the seq base is its own
                      (('hlwnet_replay', '/'), _done(2, 1))):  # a declared writer
        writer.append(node)
        verdicts.append(check(msg))
    assert [v is None for v in verdicts] == [False, False, False, True, True]
    assert verdicts[0].startswith('writer: a sample of ue_0 from a writer of node')
    assert checks.report()['by_reason']['writer'] == 3 and checks.dropped['seq'] == 0
    raw = checks.raw_filter('/hlwnet/step_done', 'hlwnet_msgs/msg/StepDone',
                            writer=lambda: ('ue_1', '/'))
    assert raw(_done(3, 2).serialize()) is False and checks.dropped['writer'] == 4
