"""Starting node processes, capturing their logs, measuring them, and stopping them.

How a node is started: ``ros2 run hlwnet_ros <node>`` when a ROS 2 install that has this
package is sourced; else the console script next to this Python (``<venv>/bin/room_sim``)
when it is installed; else ``python -m hlwnet_ros.nodes.<node>``. Each process gets its own
process group (so its children go with it), its output in ``logs/<name>.log``, and
one-thread BLAS (70 processes on 2 cores must not each spawn a thread pool).

Stopping follows ``ros2 launch``: SIGINT, then SIGTERM after ``sigint_grace_s``, then
SIGKILL after ``sigterm_grace_s``.
"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

PACKAGE = 'hlwnet_ros'
#: Executable name -> module with ``main()`` (the console scripts of setup.py).
EXECUTABLES = {
    'room_sim': 'hlwnet_ros.nodes.room_sim',
    'access_point': 'hlwnet_ros.nodes.access_point',
    'ue_agent': 'hlwnet_ros.nodes.ue_agent',
    'lb_controller': 'hlwnet_ros.nodes.lb_controller',
    'metrics_recorder': 'hlwnet_ros.nodes.metrics_recorder',
    'visualizer': 'hlwnet_ros.nodes.visualizer',
    'hlwnet_compose': 'hlwnet_ros.graph.compose',
}
#: One thread per numeric library in every node process.
SINGLE_THREAD_ENV = {'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1',
                     'MKL_NUM_THREADS': '1', 'NUMBA_NUM_THREADS': '1',
                     'PYTHONUNBUFFERED': '1'}


def ros2_has_package() -> bool:
    """Whether ``ros2 run hlwnet_ros ...`` can work: a sourced install with this package."""
    if shutil.which('ros2') is None:
        return False
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        marker = Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages'
        if prefix and (marker / PACKAGE).is_file():
            return True
    return False


def node_command(executable: str) -> list:
    """The command that starts node ``executable`` (see the module docstring)."""
    if ros2_has_package():
        return ['ros2', 'run', PACKAGE, executable]
    script = Path(sys.executable).parent / executable
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    return [sys.executable, '-m', EXECUTABLES[executable]]


class NodeProcess:
    """One started node process.

    Args:
        name: node name (``ue_7``); also the log file's name.
        executable: key of :data:`EXECUTABLES`.
        ros_args: the arguments after the command (``--ros-args ...``).
        log_dir: where ``<name>.log`` goes.
        env: environment additions.
    """

    def __init__(self, name, executable, ros_args, log_dir, env=None):
        self.name = name
        self.executable = executable
        self.command = node_command(executable) + list(ros_args)
        self.log_path = Path(log_dir) / f'{name}.log'
        self.env = dict(os.environ, **SINGLE_THREAD_ENV, **(env or {}))
        self.proc = None
        self.started_at = None
        self.ended_at = None
        self.peak_rss_mb = None
        self.peak_pss_mb = None
        """Peak proportional set size: the RSS with each shared page split among its users."""
        self.peak_private_mb = None
        """Peak private (unshared) memory, the unique set size: what this process alone adds."""
        self.stopped_by = None
        """Signal name that ended it (``None`` when it exited by itself)."""

    def start(self) -> None:
        """Launch the process (stdout and stderr to the log file)."""
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log_path, 'wb') as log:
            self.proc = subprocess.Popen(self.command, stdout=log, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL, env=self.env,
                                         start_new_session=True,
                                         preexec_fn=_end_with_parent)
        self.started_at = time.monotonic()

    @property
    def returncode(self):
        """Exit code (negative: killed by that signal), ``None`` while running."""
        if self.proc is None:
            return None
        code = self.proc.poll()
        if code is not None and self.ended_at is None:
            self.ended_at = time.monotonic()
        return code

    @property
    def alive(self) -> bool:
        """Whether the process is still running."""
        return self.proc is not None and self.returncode is None

    def cpu_s(self):
        """CPU seconds (user + system) used so far; ``None`` once the process is gone."""
        if not self.alive:
            return None
        try:
            fields = Path(f'/proc/{self.proc.pid}/stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            return None
        # fields[11], fields[12] are utime and stime (stat fields 14 and 15), in clock ticks
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')

    def sample_rss(self) -> None:
        """Read the peak resident set size (``VmHWM``) while the process lives."""
        if not self.alive:
            return
        try:
            text = Path(f'/proc/{self.proc.pid}/status').read_text()
        except OSError:
            return
        for line in text.splitlines():
            if line.startswith('VmHWM:'):
                self.peak_rss_mb = int(line.split()[1]) / 1024.0

    def sample_shared_memory(self) -> None:
        """Read PSS and private memory (``smaps_rollup``); keep the peaks seen.

        A node's RSS counts every page of the libraries it maps (Python, numpy, rclpy, Fast
        DDS), which all the graph's processes share; PSS and the private memory say what one
        more node costs. Slower to read than ``status``: sampled once a second.
        """
        if not self.alive:
            return
        try:
            text = Path(f'/proc/{self.proc.pid}/smaps_rollup').read_text()
        except OSError:  # gone, or a kernel older than 4.14
            return
        kb = {}
        for line in text.splitlines()[1:]:
            name, _, rest = line.partition(':')
            if rest.strip().endswith('kB'):
                kb[name] = int(rest.split()[0])
        if 'Pss' not in kb:
            return
        pss = kb['Pss'] / 1024.0
        private = (kb.get('Private_Clean', 0) + kb.get('Private_Dirty', 0)) / 1024.0
        self.peak_pss_mb = max(pss, self.peak_pss_mb or 0.0)
        self.peak_private_mb = max(private, self.peak_private_mb or 0.0)

    def signal(self, sig) -> None:
        """Send ``sig`` to the process group."""
        if self.alive:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def log_tail(self, lines: int = 5) -> str:
        """The last ``lines`` lines of the log."""
        try:
            text = self.log_path.read_text(errors='replace')
        except OSError:
            return ''
        return '\n'.join(text.rstrip().splitlines()[-lines:])


def _end_with_parent() -> None:
    """In the child before exec: SIGTERM when the orchestrator dies (Linux's PDEATHSIG).

    A node of its own session outlives a killed orchestrator otherwise, and idles on the
    domain for good (a later graph on that domain would count it as one of its own).
    """
    if _PRCTL is not None:  # loaded beforehand: nothing is imported between fork and exec
        _PRCTL(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG = 1


def _load_prctl():
    try:
        import ctypes
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # not Linux: the orchestrator's stop_all only
        return None


_PRCTL = _load_prctl()


def stop_all(procs, sigint_grace_s: float = 5.0, sigterm_grace_s: float = 5.0) -> None:
    """SIGINT every live process, then SIGTERM, then SIGKILL (the ``ros2 launch`` order)."""
    for sig, grace in ((signal.SIGINT, sigint_grace_s), (signal.SIGTERM, sigterm_grace_s),
                       (signal.SIGKILL, 5.0)):
        live = [p for p in procs if p.alive]
        if not live:
            return
        for p in live:
            p.stopped_by = sig.name
            p.signal(sig)
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(p.alive for p in live):
            time.sleep(0.05)
    for p in procs:
        if p.proc is not None:
            p.proc.wait()
