"""Where the ROS 2 wheels are missing, ``auto`` falls back to Cyclone DDS and the graph runs.

rclpy is hidden from every interpreter of the run (the orchestrator and each node
process) by a ``sitecustomize`` on ``PYTHONPATH`` whose import hook refuses ``rclpy``, as
on a platform where ``make venv ROS_DEPS=`` left it out.
"""

import json
import os
import subprocess
import sys
import textwrap

HIDE_RCLPY = textwrap.dedent('''
    import importlib.abc
    import sys


    class _NoRclpy(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name == 'rclpy' or name.startswith('rclpy.'):
                raise ModuleNotFoundError(f'No module named {name!r} (hidden by the test)')
            return None


    sys.meta_path.insert(0, _NoRclpy())
''')


def test_auto_falls_back_to_cyclonedds_without_rclpy(domain, tmp_path, repo_root):
    shim = tmp_path / 'shim'
    shim.mkdir()
    (shim / 'sitecustomize.py').write_text(HIDE_RCLPY)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               PYTHONPATH=os.pathsep.join([str(shim), str(repo_root)]))
    env.pop('HLWNET_MIDDLEWARE', None)  # auto
    probe = subprocess.run(
        [sys.executable, '-c', 'from hlwnet_ros.middleware import backend; '
         'print(backend.select()); import rclpy'],
        env=env, capture_output=True, text=True, timeout=120)
    assert "('cyclonedds', 'HLWNET_MIDDLEWARE=auto and rclpy is not importable')" \
        in probe.stdout, probe.stdout + probe.stderr
    assert 'hidden by the test' in probe.stderr  # the hook did hide it
    out = tmp_path / 'run'
    run = subprocess.run(
        [sys.executable, '-m', 'hlwnet_ros', 'run', '--policy', 'ms-atcnn', '--ues', '2',
         '--duration', '0.3', '--seed', '4', '--out', str(out), '--quiet'],
        env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['graph']['middleware']['backend'] == 'cyclonedds'
    assert summary['graph']['complete'] and summary['lost_messages'] == 0
