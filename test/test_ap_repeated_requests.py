"""An AP answers a repeated handover request (its first reply was lost) as it did the first.

:class:`~hlwnet_ros.nodes.calls.ServiceCalls` sends a call again when no reply comes; the
AP must not count a second admission or refuse a second release of the same handover.
The AP runs in a process of its own (a node module binds its backend when imported), on
the default backend, and is called over the middleware by a plain client.
"""

import json
import os
import subprocess
import sys

SCRIPT = r'''
import json
from hlwnet_ros.middleware import backend
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.access_point import AccessPoint
mw = backend.load()
ap = AccessPoint(['--ros-args', '-p', 'ap_id:=3', '-p', 'signalling_delay_s:=0.0'])
ue = mw.Node('ue_0', argv=[])
admit_t, release_t = ap.srv_type(topics.ADMIT_TYPE), ap.srv_type(topics.RELEASE_TYPE)
admit = ue.create_client(admit_t, topics.admit_service(3))
release = ue.create_client(release_t, topics.release_service(3))
assert ue.wait_for(lambda: admit.service_is_ready() and release.service_is_ready(), 20.0)

def ask(client, request):
    future = client.call_async(request)
    assert ue.wait_for(lambda: future.done(), 10.0), 'no reply'
    return future.result()

out = {}
join = admit_t.Request(handover_id=7, step=0, ue_id=0, from_ap=-1, to_ap=3,
                       rate_mbps=10.0, sinr_db=20.0)
first, again = ask(admit, join), ask(admit, join)
out['admit'] = [first.accepted, again.accepted, first.n_attached, again.n_attached,
                first.ap_received.nanosec == again.ap_received.nanosec
                and first.ap_received.sec == again.ap_received.sec, ap.members.admitted]
leave = release_t.Request(handover_id=8, step=1, ue_id=0, ap_id=3, new_ap=5)
first, again = ask(release, leave), ask(release, leave)
out['release'] = [first.released, again.released, again.n_attached, ap.members.released]
other = admit_t.Request(handover_id=9, step=2, ue_id=0, from_ap=-1, to_ap=3,
                        rate_mbps=10.0, sinr_db=20.0)
out['new_admit'] = [ask(admit, other).accepted, ap.members.admitted]
print(json.dumps(out))
mw.shutdown()
'''


def test_repeated_admission_and_release_get_the_first_answer(domain):
    """Same handover id twice: one admission, one release, both answers the same."""
    done = subprocess.run([sys.executable, '-c', SCRIPT], env=dict(os.environ),
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr[-3000:]
    got = json.loads(done.stdout.strip().splitlines()[-1])
    assert got['admit'] == [True, True, 1, 1, True, 1]
    assert got['release'] == [True, True, 0, 1]
    assert got['new_admit'] == [True, 2]  # a new handover id is a new admission
