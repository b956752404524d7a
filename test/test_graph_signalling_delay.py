"""An emulated backhaul delay in lockstep: sim time, deterministic, make-before-break.

Composed graphs (one process, Cyclone DDS on loopback). The delay-0 graph equals the
engine (``test_graph_equality.py``); here a delay moves each handover's commit to the
first step at least the delay after the request, the same way in every run.
"""

import pytest

from hlwnet_ros.bench.graph import placeholder_msnn
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.equality import engine_summary
from hlwnet_ros.graph.orchestrator import RunOptions, run_graph
from hlwnet_ros.scenario import PRESETS

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""


@pytest.fixture(scope='module')
def cfg(tmp_path_factory):
    """MS-ATCNN with short MSNN intervals, 6 UEs over 2 s at 5 m/s: about ten handovers."""
    msnn = placeholder_msnn(tmp_path_factory.mktemp('msnn'), PRESETS['ji2024'])
    return RunConfig(policy='ms-atcnn', ues=6, speed_mps=5.0, duration_s=2.0, seed=2,
                     policy_options={'msnn_models': str(msnn)})


def _run(cfg, out, delay_s, jitter_s=0.0):
    opts = RunOptions(out_dir=str(out), compose=True, signalling_delay_s=delay_s,
                      signalling_jitter_s=jitter_s, step_timeout_s=20.0)
    outcome = run_graph(cfg, opts, log=lambda text: None)
    assert outcome.exit_code == 0, outcome.message
    return outcome.summary


def _trace(summary) -> dict:
    keys = ('throughput_mbps', 'per_ue_throughput_mbps', 'satisfaction', 'handovers',
            'lb_executions_per_ue', 'mean_update_interval_s', 'signalling_latency_sim_ms',
            'signalling_attempts')
    return {key: summary[key] for key in keys}


def test_same_seed_and_delay_give_the_same_trace(domain, tmp_path, cfg):
    """50 ms +/- 20 ms twice: identical metrics, and sim latencies within the jitter."""
    first = _run(cfg, tmp_path / 'a', 0.05, 0.02)
    second = _run(cfg, tmp_path / 'b', 0.05, 0.02)
    assert _trace(first) == _trace(second)
    assert first['signalling_attempts'] > 0 and first['graph']['complete']
    sim = first['signalling_latency_sim_ms']
    # commit at the first 10 ms step at least 30..70 ms after the request
    assert 30.0 <= sim['end_to_end']['p50'] <= 80.0 and sim['end_to_end']['p99'] <= 80.0
    assert sim['admit'] == sim['end_to_end'] and sim['request']['p99'] == 0.0
    assert first['graph']['room_sim']['association_mismatches'] == 0


def test_a_fixed_delay_is_the_sim_latency_of_every_handover(domain, tmp_path, cfg):
    """30 ms, no jitter: each handover commits exactly 3 steps later; the numbers move."""
    summary = _run(cfg, tmp_path / 'run', 0.03)
    sim = summary['signalling_latency_sim_ms']['end_to_end']
    assert sim == {'p50': 30.0, 'p90': 30.0, 'p99': 30.0}
    assert summary['graph']['signalling_delay_ms'] == 30.0
    engine = engine_summary(cfg)
    assert summary['handovers']['total'] > 0
    assert summary['throughput_mbps'] != engine['throughput_mbps']  # the UEs moved later
