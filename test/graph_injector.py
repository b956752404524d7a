"""A hostile participant for the graph tests: forged, replayed and flooding samples.

:class:`Injector` is an ``on_discovered`` hook (as :func:`graph_checks.kill_at_step`): it
makes a node of the test's middleware (a plain rclpy node on rclpy, a Cyclone one on Cyclone
DDS), records the graph's real samples raw through the probe, and once step ``at_step`` has
been served sends, in about a second:

* **forged** well-formed samples of another run id (StepDone, UeFeedback, ApState and a
  StepThroughput of 48,000 Mbps) for the current and the next step;
* **replayed** real samples of the first steps as they were sent (their run id and
  ``seq``), and one with its step moved to the next step (an out-of-order ``seq``);
* **malformed** samples with the run's own id (a NaN SINR, wrong sizes, an unknown UE and
  AP id, step 2^63), as a forger that read the run id would send them;
* a **flood**: ``flood`` copies of a stale ``/ue_0/channel_state`` (half of them with
  another run id) and ``flood // 5`` future-step UeFeedback of another run id.

``state`` gets ``sent`` (``{topic: samples sent}``), ``flood_s``, ``done`` once it has all gone
out, and each process's peak RSS (``VmHWM``, MB) just before (``rss_before``) and
:data:`SETTLE_S` after it (``rss_after``). A writer whose history is full (Fast DDS keeps
5,000 samples) makes the injector wait: the flood goes at the pace the readers take it.
"""

import time

from hlwnet_ros.middleware.qos import RELIABLE, RELIABLE_KEEP_ALL
from hlwnet_ros.nodes import topics as T
from hlwnet_ros.nodes.conversions import RUN_ID_OFFSET, STEP_OFFSET, raw_run_id

RETRIES = 400
SETTLE_S = 1.0
"""Seconds after the flood at which the nodes' peak RSS is read (``rss_after``)."""
NODE = 'hlwnet_injector'
"""Its node name (declare it with ``RunOptions.allow_writers`` where the run must go on)."""


def _with_u64(data, offset, value) -> bytes:
    data = bytes(data)
    return data[:offset] + int(value).to_bytes(8, 'little') + data[offset + 8:]


class Injector:
    """The hook (see the module docstring)."""

    def __init__(self, state, at_step=40, flood=10_000):
        self.state, self.at_step, self.flood = state, at_step, flood
        self.captured = {}

    def __call__(self, probe):
        """Make the injector node and its publishers; capture and wait for the step."""
        import hlwnet_ros.middleware as mw
        self.mw = mw
        self.node = mw.Node(NODE, argv=[])
        self.types = {t: mw.get_message_type(n) for t, n in (
            (T.STEP_DONE, T.TYPES[T.STEP_DONE]), (T.FEEDBACK, T.TYPES[T.FEEDBACK]),
            (T.THROUGHPUT, T.TYPES[T.THROUGHPUT]), (T.ap_state(0), T.AP_STATE_TYPE),
            (T.channel_state(0), T.CHANNEL_STATE_TYPE))}
        # keep-all: every sample sent reaches every reader (the test counts the drops)
        self.pubs = {t: self.node.create_publisher(cls, t, RELIABLE_KEEP_ALL)
                     for t, cls in self.types.items()}
        self.sent = self.state['sent'] = {t: 0 for t in self.types}
        for topic, cls in self.types.items():
            # keep-last: the probe does not spin while it floods, and a full keep-all reader
            # of its own would hold up the injector's writer
            probe.create_subscription(cls, topic, self._capture(topic), RELIABLE(10),
                                      raw=True)
        probe.create_subscription(self.types[T.THROUGHPUT], T.THROUGHPUT, self._on_step,
                                  T.RECORDER_QOS)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and any(p.get_subscription_count() < 1
                                                  for p in self.pubs.values()):
            mw.spin_once(probe, timeout_sec=0.05)

    def _send(self, topic, msg=None, data=None) -> None:
        pub = self.pubs[topic]
        for _ in range(RETRIES):
            try:
                pub.publish(msg) if data is None else pub.publish_raw(data)
                break
            except Exception:  # noqa: BLE001 - Fast DDS: the writer's history is full
                time.sleep(0.005)  # its readers take the flood at their pace
        else:
            raise RuntimeError(f'{topic}: the injector could not publish')
        self.sent[topic] += 1

    def _capture(self, topic):
        def keep(data):
            self.captured.setdefault(topic, []).append(bytes(data))
        return keep

    def _on_step(self, msg):
        if self.state.get('done') and 'rss_after' not in self.state and \
                time.monotonic() >= self.state['flood_end'] + SETTLE_S:
            self.state['rss_after'] = self._peak_rss()
        if msg.step < self.at_step or 'done' in self.state:
            return
        self.state['done'] = False
        self.state['rss_before'] = self._peak_rss()
        started = time.monotonic()
        self._forge(int(msg.step) + 1)
        self._malformed(int(msg.step) + 1)
        self._replay(int(msg.step) + 1)
        self._flood(int(msg.step) + 1)
        self.state['flood_end'] = time.monotonic()
        self.state['flood_s'] = self.state['flood_end'] - started
        self.state['done'] = True

    def _peak_rss(self) -> dict:
        procs = self.state.get('procs', [])
        for p in procs:
            p.sample_rss()
        return {p.name: p.peak_rss_mb for p in procs}

    def _forge(self, step) -> None:
        run_id = raw_run_id(self.captured[T.channel_state(0)][-1]) ^ 0x5A5A
        done, fb = self.types[T.STEP_DONE], self.types[T.FEEDBACK]
        for n in (step, step + 1):
            for k in range(3):
                self._send(T.STEP_DONE, done(run_id=run_id, step=n, role=done.ROLE_UE,
                                             entity_id=k))
                self._send(T.FEEDBACK, fb(run_id=run_id, step=n, ue_id=k, n_aps=2,
                                          sinr_db=[30.0, 30.0], host_ap=1,
                                          next_interval_s=0.01, effect_step=n))
            self._send(T.ap_state(0), self.types[T.ap_state(0)](
                run_id=run_id, step=n, ap_id=0, n_attached=3, attached_ues=[0, 1, 2],
                time_share=[0.3, 0.3, 0.3]))
            self._send(T.THROUGHPUT, self.types[T.THROUGHPUT](
                run_id=run_id, step=n, n_ues=3, throughput_mbps=[16000.0] * 3,
                association=[0, 0, 0], network_throughput_mbps=48000.0))

    def _malformed(self, step) -> None:
        run_id = raw_run_id(self.captured[T.channel_state(0)][-1])  # the run's own
        fb, ap = self.types[T.FEEDBACK], self.types[T.ap_state(0)]
        for sinr, ue, n in (([float('nan'), 1.0], 0, step), ([1.0, 1.0, 1.0], 0, step),
                            ([1.0, 1.0], 99, step), ([1.0, 1.0], 0, 2 ** 63)):
            self._send(T.FEEDBACK, fb(run_id=run_id, step=n, ue_id=ue, n_aps=2, sinr_db=sinr,
                                      host_ap=0, next_interval_s=0.01, effect_step=step))
        self._send(T.ap_state(0), ap(run_id=run_id, step=step, ap_id=7, n_attached=1,
                                     attached_ues=[0], time_share=[1.0]))

    def _replay(self, step) -> None:
        for topic, samples in list(self.captured.items()):
            # early ones (every reader has them): their run id and seq as they were sent
            for data in samples[:3]:
                self._send(topic, data=data)
            if topic != T.THROUGHPUT:  # the first, moved to the next step: seq out of order
                self._send(topic, data=_with_u64(samples[0], STEP_OFFSET, step))

    def _flood(self, step) -> None:
        stale = self.captured[T.channel_state(0)][0]
        other = _with_u64(stale, RUN_ID_OFFSET, raw_run_id(stale) + 1)
        for i in range(self.flood):
            self._send(T.channel_state(0), data=stale if i % 2 else other)
        fb = self.types[T.FEEDBACK]
        run_id = raw_run_id(stale) + 1
        for i in range(self.flood // 5):
            self._send(T.FEEDBACK, fb(run_id=run_id, step=step + 1 + i % 50, ue_id=0, n_aps=2,
                                      sinr_db=[1.0, 1.0], host_ap=0, next_interval_s=0.01,
                                      effect_step=step + 1))
