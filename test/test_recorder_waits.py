"""How long metrics_recorder waits: for the graph to come up, then for a silent simulator."""

import json
import os
import subprocess
import sys
import time

from hlwnet_ros.middleware.testing import isolate


def test_the_recorder_waits_start_timeout_for_the_first_step(monkeypatch, request, tmp_path):
    """No graph at all: it waits ``start_timeout_s`` (not the 3 s idle rule), then writes."""
    isolate(monkeypatch, request.node.name)
    started = time.monotonic()
    out = subprocess.run(
        [sys.executable, '-m', 'hlwnet_ros.nodes.metrics_recorder', '--ros-args', '-p',
         'start_timeout_s:=6.0', '-p', 'step_timeout_s:=1.0', '-p', 'finish_timeout_s:=1.0',
         '-p', f'output_dir:={tmp_path}'], capture_output=True, text=True, timeout=120,
        env=dict(os.environ))
    waited = time.monotonic() - started
    assert 'no served step within 6 s' in out.stderr + out.stdout, out.stderr[-2000:]
    assert waited >= 6.0
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['graph']['complete'] is False


def test_room_sim_and_the_recorder_wait_as_long_as_the_orchestrator(tmp_path):
    """The params file gives both ``--discovery-timeout``, in a form rcl parses (no aliases)."""
    import yaml
    from hlwnet_ros.engine.run_config import RunConfig
    from hlwnet_ros.graph.orchestrator import RunOptions, write_params
    path = tmp_path / 'params.yaml'
    write_params(RunConfig(policy='sss-ttt', ues=2, duration_s=1.0),
                 RunOptions(out_dir=str(tmp_path), discovery_timeout_s=345.0), path)
    text = path.read_text()
    assert '&id' not in text and '*id' not in text  # rcl: "Will not support aliasing"
    params = yaml.safe_load(text)
    for node in ('/room_sim', '/metrics_recorder'):
        assert params[node]['ros__parameters'] == {'start_timeout_s': 345.0}
