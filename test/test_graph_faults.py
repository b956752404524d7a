"""Faults in a recorded run: a killed UE agent, an interrupted recorder.

One process per node in a two-AP room (``lifi_grid=1``, sss-ttt: no trained models needed)
so the process count stays small; real Cyclone DDS on loopback, a domain per test.
"""

import json
import signal

import pytest
import yaml

from hlwnet_ros.bags.reader import BagReader
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.graph.orchestrator import EXIT_DEGRADED, RunOptions, run_graph
from hlwnet_ros.nodes import topics
from hlwnet_ros.scenario import load_scenario

from graph_checks import kill_at_step, open_with_rosbags

EVERY_BACKEND = True
"""Each test that takes ``domain`` runs on every available middleware backend."""

SMALL = load_scenario('ji2024', ['lifi_grid=1'])


def test_a_killed_agent_is_reported_and_the_bag_stays_valid(domain, tmp_path):
    """ue_2 gets SIGKILL at step 10: exit 3, ue_2 named, zero throughput after, a valid bag."""
    state = {}
    # 3 s: at 1 s a fast backend could run all 100 steps before the probe matched
    cfg = RunConfig(policy='sss-ttt', ues=6, duration_s=3.0, seed=4, scenario=SMALL)
    kill = kill_at_step(state, 'ue_2', 10, signal.SIGKILL)

    def on_discovered(probe):
        state['shm'] = {p.name: fast_dds_shm_maps(p.proc.pid) for p in state['procs']}
        kill(probe)
    opts = RunOptions(out_dir=str(tmp_path), step_timeout_s=2.0, on_discovered=on_discovered,
                      adjust_processes=lambda procs: state.update(procs=procs))
    outcome = run_graph(cfg, opts, log=lambda t: None)
    assert state.get('ue_2'), 'the kill never happened'
    # no node holds Fast DDS shared memory that a kill could leave locked or behind
    assert {name: maps for name, maps in state['shm'].items() if maps} == {}
    assert outcome.exit_code == EXIT_DEGRADED, outcome.message
    summary = json.loads((tmp_path / 'summary.json').read_text())
    graph = summary['graph']
    assert graph['nodes_lost'] == ['ue_2'] and set(graph['lost_nodes']) == {'ue_2'}
    assert graph['room_sim']['lost']['ue_2'] >= 10 and graph['steps_recorded'] == cfg.n_steps
    assert 'ue_2' in outcome.message
    with BagReader(tmp_path) as bag:
        thr = [m.throughput_mbps for _, _, m in bag.messages([topics.THROUGHPUT])]
        *_, (_, _, last_frame) = bag.messages([topics.MARKERS])
    # the visualizer's last frame: ue_2 grey and labelled lost, nobody else
    lost_labels = [m.id for m in last_frame.markers if m.ns == 'ue_lost' and m.action == 0]
    sphere = next(m for m in last_frame.markers if m.ns == 'ue' and m.id == 2)
    assert lost_labels == [2] and (sphere.color.r, sphere.color.g) == pytest.approx((0.5, 0.5))
    # zero from the step it was declared lost (a loaded host may deliver step 10's
    # throughput to the killing probe a few steps late, so that step is not fixed)
    lost_at = graph['room_sim']['lost']['ue_2']
    assert lost_at < cfg.n_steps - 10 and len(thr) == cfg.n_steps
    assert all(row[2] == 0.0 for row in thr[lost_at:])
    assert any(row[2] > 0.0 for row in thr[:10])
    assert open_with_rosbags(tmp_path) == summary['messages']


def fast_dds_shm_maps(pid) -> list:
    """The Fast DDS shared-memory files (``/dev/shm/fastrtps_*``) process ``pid`` maps."""
    with open(f'/proc/{pid}/maps', encoding='utf-8') as fh:
        return sorted({line.split()[-1] for line in fh if '/dev/shm/fastrtps' in line})


def test_an_interrupted_recorder_leaves_a_finalised_bag(domain, tmp_path):
    """metrics_recorder gets SIGINT mid-run: its bag is closed and opens in rosbags."""
    state = {}
    cfg = RunConfig(policy='sss-ttt', ues=1, duration_s=2.0, seed=2, scenario=SMALL)
    opts = RunOptions(out_dir=str(tmp_path), step_timeout_s=2.0,
                      on_discovered=kill_at_step(state, 'metrics_recorder', 30,
                                                 signal.SIGINT),
                      adjust_processes=lambda procs: state.update(procs=procs))
    run_graph(cfg, opts, log=lambda t: None)
    assert state.get('metrics_recorder')
    meta = yaml.safe_load((tmp_path / 'metadata.yaml').read_text())
    count = meta['rosbag2_bagfile_information']['message_count']
    assert count > 30 and open_with_rosbags(tmp_path) == count
