"""``hlwnet run``: start the node graph, wait until it is discovered, run it, stop it.

:func:`run_graph` writes ``<out>/params.yaml`` (a ROS 2 params file: the run's shared
parameters under ``/**``), starts every node as its own process (or all in one with
``compose``), waits until a probe node sees every expected node and endpoint (the
:mod:`.contract`; a timeout names what is missing, a node that exits early is reported with
the end of its log), lets the lockstep run to its end, stops what still runs (SIGINT,
SIGTERM, SIGKILL), and completes ``<out>/summary.json``: the recorder's metrics (the keys
of ``hlwnet simulate``'s JSON) plus a ``graph`` section with the nodes, their exit codes and
peak RSS, the timings and any lost node. Logs are in ``<out>/logs/<node>.log``.

Exit codes: 0 every node ran to the end; 3 the run completed degraded (a node was lost);
1 it failed (no graph, no summary, or the simulator did not finish).
"""

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import yaml

from hlwnet_ros.graph.compose import NO_RECORDER
from hlwnet_ros.graph.contract import GraphShape, expectations
from hlwnet_ros.graph.launcher import SINGLE_THREAD_ENV, NodeProcess, stop_all
from hlwnet_ros.graph.run_report import cpu_by_kind, run_cpu, rss_by_kind
from hlwnet_ros.nodes import topics
from hlwnet_ros.nodes.run_params import params_from_config

EXIT_OK, EXIT_FAILED, EXIT_DEGRADED = 0, 1, 3
#: room_sim.json keys copied into the summary's graph section (``mode`` comes from here).
MODE_KEYS = ('rtf_target', 'rtf_achieved', 'late_steps', 'late_step_fraction',
             'ue_steps_skipped')
PROBE_NODE = 'hlwnet_orchestrator'
POLL_S = 0.1


@dataclass
class RunOptions:
    """How to run the graph (besides the :class:`RunConfig`)."""

    out_dir: str
    overwrite: bool = False
    """Replace a previous run in ``out_dir`` (else a non-empty folder is refused)."""
    compose: bool = False
    mode: str = 'lockstep'
    """``lockstep`` (the simulator waits for every node) or ``realtime`` (wall clock)."""
    rtf: float = 1.0
    """Realtime: target real-time factor."""
    signalling_delay_s: float = 0.0
    """Emulated backhaul delay of a handover admission (``--signalling-delay``)."""
    signalling_jitter_s: float = 0.0
    discovery_timeout_s: float = 120.0
    step_timeout_s: float = 30.0
    run_timeout_s: Optional[float] = None
    """Wall-clock limit after discovery; default 120 s + 0.5 s per simulated step."""
    markers: bool = True
    """Run the ``visualizer`` node (``/hlwnet/markers``; ``--no-markers`` turns it off)."""
    foxglove: Optional[tuple] = None
    """``(host, port)`` of a Foxglove WebSocket server in the visualizer (``--foxglove``)."""
    extra_params: dict = field(default_factory=dict)
    """More shared parameters (e.g. ``service_timeout_s``)."""
    adjust_processes: Optional[object] = None
    """``callback(processes)`` before they start (tests replace a node's command)."""
    run_id: Optional[int] = None
    """The run id every node stamps and checks (default: drawn at random)."""
    allow_writers: tuple = ()
    """Node names outside the graph allowed to write its topics (``--allow-writer``)."""
    on_discovered: Optional[object] = None
    """``callback(probe_node)`` run once the graph is discovered (the conformance checks);
    the probe keeps spinning until the run ends, so its subscriptions see the run."""


@dataclass
class RunOutcome:
    """What :func:`run_graph` found."""

    exit_code: int
    summary: Optional[dict]
    message: str
    processes: list


def write_params(cfg, opts: RunOptions, path: Path) -> None:
    """The ROS 2 params file of the run (shared values under ``/**``)."""
    if opts.run_id is None:  # every writer of a params file (run_graph, run_here) draws one
        from hlwnet_ros.nodes.run_params import new_run_id
        opts.run_id = new_run_id()
    # realtime nodes keep wall clocks: room_sim paces by it, delayed replies wait on it
    shared = params_from_config(cfg, step_timeout_s=float(opts.step_timeout_s),
                                expect_recorder=True, use_sim_time=opts.mode == 'lockstep',
                                output_dir=str(Path(opts.out_dir).resolve()),
                                mode=opts.mode, rtf=float(opts.rtf),
                                signalling_delay_s=float(opts.signalling_delay_s),
                                signalling_jitter_s=float(opts.signalling_jitter_s),
                                expect_visualizer=bool(opts.markers), run_id=opts.run_id,
                                allow_writers='; '.join(opts.allow_writers),
                                **_foxglove_params(opts), **opts.extra_params)
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write('# hlwnet run: the parameters every node of this run was started with\n')
        # room_sim and the recorder wait for the graph as long as the orchestrator does
        # (their own default, 120 s, would end a big graph --discovery-timeout allows); one
        # mapping per node: PyYAML writes a shared one as an alias, which rcl refuses
        waits = {f'/{node}': {'ros__parameters': {
            'start_timeout_s': float(opts.discovery_timeout_s)}}
            for node in (topics.SIM_NODE, topics.RECORDER_NODE)}
        yaml.safe_dump({'/**': {'ros__parameters': shared}, **waits}, fh, sort_keys=False)


def _foxglove_params(opts: RunOptions) -> dict:
    """The visualizer's ``foxglove_host`` / ``foxglove_port`` (none without ``--foxglove``)."""
    if opts.foxglove is None:
        return {}
    return {'foxglove_host': str(opts.foxglove[0]), 'foxglove_port': int(opts.foxglove[1])}


def plan_processes(cfg, opts: RunOptions, params_file: Path, log_dir: Path) -> list:
    """The :class:`NodeProcess` of every node (not started)."""
    base = ['--ros-args', '--params-file', str(params_file)]
    from hlwnet_ros.nodes.deciders import uses_controller

    def node(name, exe, **params):
        extra = ['-r', f'__node:={name}'] + [a for k, v in params.items()
                                             for a in ('-p', f'{k}:={v}')]
        return NodeProcess(name, exe, base + extra, log_dir)
    if opts.compose and opts.mode == 'realtime':
        # the recorder beside the container, as `ros2 bag record` would be: its ~45 us per
        # message of bag writing would otherwise share the one loop that paces the steps
        return [NodeProcess('hlwnet_compose', 'hlwnet_compose', [NO_RECORDER] + base, log_dir),
                node(topics.RECORDER_NODE, 'metrics_recorder')] + \
            ([node(topics.VISUALIZER_NODE, 'visualizer')] if opts.markers else [])
    if opts.compose:
        return [NodeProcess('hlwnet_compose', 'hlwnet_compose', base, log_dir)]
    procs = [node(topics.SIM_NODE, 'room_sim')]
    procs += [node(topics.ap_node(a), 'access_point', ap_id=a)
              for a in range(cfg.scenario.n_aps)]
    procs += [node(topics.ue_node(k), 'ue_agent', ue_id=k) for k in range(cfg.ues)]
    if uses_controller(cfg.policy):
        procs.append(node(topics.CONTROLLER_NODE, 'lb_controller'))
    procs.append(node(topics.RECORDER_NODE, 'metrics_recorder'))
    if opts.markers:
        procs.append(node(topics.VISUALIZER_NODE, 'visualizer'))
    return procs


def graph_shape(cfg, markers: bool = False) -> GraphShape:
    """The :class:`GraphShape` of a run of ``cfg`` (with the recorder; the visualizer too)."""
    from hlwnet_ros.nodes.run_params import RunParams
    params = RunParams(scenario=cfg.scenario, policy=cfg.policy, interval_s=cfg.interval_s,
                       n_ues=cfg.ues, speed_mps=cfg.speed_mps, mobility=cfg.mobility,
                       duration_s=cfg.duration_s, seed=cfg.seed,
                       condition_info=cfg.condition_info, runtime_lag=cfg.runtime_lag)
    return GraphShape.of(params, recorder=True, bag=True,  # the recorder always writes a bag
                         visualizer=markers)


def _warm_map(cfg) -> None:
    """Build the SINR map once here, so room_sim only loads it from the disk cache."""
    if cfg.scenario.channel_mode == 'map':
        from hlwnet_ros.physics.sinr_map import load_or_build
        load_or_build(cfg.scenario)


def run_graph(cfg, opts: RunOptions, log=print) -> RunOutcome:
    """Run ``cfg`` (one trial, seed ``cfg.seed``) as a node graph; see the module docstring."""
    out = Path(opts.out_dir)
    log_dir = out / 'logs'
    params_file = out / 'params.yaml'
    import hlwnet_ros.middleware as mw
    on_rclpy = mw.backend_name() == 'rclpy'
    procs = plan_processes(cfg, opts, params_file, log_dir)  # nothing started or written
    from hlwnet_ros.graph.capacity import check_capacity  # refused before anything is written
    check_capacity([p.executable for p in procs], mw.backend_name())
    from hlwnet_ros.graph.domain_guard import refuse_if_live
    from hlwnet_ros.middleware.discovery_config import domain_id
    probes = []  # made only when the domain is in use; it is the run's probe then
    try:
        refuse_if_live(domain_id(), lambda: probes.append(mw.Node(PROBE_NODE, argv=[])) or
                       probes[0])
    except BaseException:
        mw.shutdown()
        raise
    from hlwnet_ros.output_folder import claim_run_folder
    claim_run_folder(out, overwrite=opts.overwrite, log=log)  # the first write of the run
    log_dir.mkdir(parents=True, exist_ok=True)
    write_params(cfg, opts, params_file)  # draws the run id unless opts has one
    _warm_map(cfg)
    if on_rclpy:
        _ros_environment(procs, out)
    probe = probes[0] if probes else mw.Node(PROBE_NODE, argv=[])
    if opts.adjust_processes is not None:
        opts.adjust_processes(procs)
    timings = {}
    try:
        started = time.monotonic()
        for p in procs:
            p.start()
        log(f'started {len(procs)} process(es); waiting for the graph')
        from hlwnet_ros.graph.writer_watch import WriterWatch
        # watched from the start: another graph started at the same moment can be gone
        # (stopped by its own watch) before this one is discovered, and its nodes under
        # our names are seen only while they live
        watch = WriterWatch(probe, cfg.ues, cfg.scenario.n_aps,
                            tuple(opts.allow_writers) + (PROBE_NODE,))
        problem = _wait_for_graph(probe, graph_shape(cfg, opts.markers), procs, opts, watch,
                                  timings)
        timings['discovery_s'] = time.monotonic() - started
        if problem:
            return _fail(procs, problem)
        doubled = 'foreign_writers' in timings  # another graph: no run, straight to the end
        if doubled:
            log('stopped while the graph came up: its node names are written from two '
                'participants')
        elif _finished(procs, opts):
            log(f'the graph ran to its end within {timings["discovery_s"]:.1f} s, before '
                f'this process had discovered all of it')
        else:
            log(f'graph discovered in {timings["discovery_s"]:.1f} s; running '
                f'{cfg.n_steps} {opts.mode} steps')
        if opts.on_discovered is not None and not doubled:
            opts.on_discovered(probe)
        run_start = time.monotonic()
        cpu_start = _cpu(procs)
        timings['startup_cpu_s'] = cpu_start
        for p in procs:
            p.cpu_at_start_s = getattr(p, 'cpu_used_s', 0.0)
        problem = None if doubled else _wait_for_end(procs, opts, cfg, probe, watch, timings)
        timings['run_s'] = time.monotonic() - run_start
        timings['run_cpu_s'] = timings.pop('cpu_at_end', _cpu(procs)) - cpu_start
    except BaseException:  # an interrupt, or a bug of a hook: no node outlives the run
        stop_all(procs)
        raise
    finally:
        mw.shutdown()
    for p in procs:
        p.sample_rss()
        p.sample_shared_memory()
    stop_all(procs)
    if on_rclpy:  # what a killed Fast DDS process left in /dev/shm
        from hlwnet_ros.middleware.ros_env import clean_stale_shm
        clean_stale_shm()
    return _outcome(cfg, opts, procs, timings, problem)


def _ros_environment(procs, out: Path) -> None:
    """Give rclpy node processes the venv's ROS environment and the graph's discovery.

    The probe of this process counts as a participant and follows the same discovery
    settings (set here before its ``rclpy.init``).
    """
    from hlwnet_ros.middleware import ros_env
    env = ros_env.process_environment(participants=len(procs) + 1, profile_dir=out / 'dds')
    from hlwnet_ros.middleware.rclpy_backend import first_discovery
    first = first_discovery()
    # Fast DDS reads its profile once per process: a process that already ran rclpy with
    # other settings (an earlier, smaller graph) keeps them for its probe, one more
    # loopback participant that the nodes' discovery reaches either way
    probe_env = dict(env)
    if env.get(ros_env.PROFILE_ENV) and ros_env.is_ours(env[ros_env.PROFILE_ENV]):
        # the same profile in a per-user file: this process's environment outlives the run
        # folder (a temporary one is deleted), and a later run must not find a dead path
        probe_env[ros_env.PROFILE_ENV] = str(ros_env.write_loopback_profile())
    if first is None or first == (probe_env.get(ros_env.RANGE_ENV),
                                  probe_env.get(ros_env.PROFILE_ENV)):
        for key in (ros_env.RANGE_ENV, ros_env.PROFILE_ENV):
            if key in probe_env:
                os.environ[key] = probe_env[key]
    for p in procs:
        p.env.update(env)
        p.env.update(SINGLE_THREAD_ENV)


def _middleware() -> dict:
    import hlwnet_ros.middleware as mw
    from hlwnet_ros.middleware.ros_env import middleware_identity
    return middleware_identity(mw.backend_name())


def _early_exits(procs, finishers=()) -> list:
    return [p for p in procs if p.returncode is not None and p.name not in finishers]


def _finishers(opts) -> set:
    """The processes whose exit ends a run: the simulator (or the composed graph), the recorder."""
    return {'hlwnet_compose', topics.RECORDER_NODE} if opts.compose else \
        {topics.SIM_NODE, topics.RECORDER_NODE}


def _finished(procs, opts) -> bool:
    """Whether a finisher has exited 0: the graph ran to its end."""
    return any(p.returncode == 0 for p in procs if p.name in _finishers(opts))


def _wait_for_graph(probe, shape, procs, opts, watch, timings) -> Optional[str]:
    """``None`` once the graph is complete; else why it never was.

    The nodes start stepping when they see each other, not when this probe sees them: a
    short composed run (in-process discovery is instant) can end before the probe's
    cross-process discovery does. A finisher that exited 0 ran the whole graph, so that
    counts as discovered; whether the run was complete is the recorder's summary's to say.
    """
    import hlwnet_ros.middleware as mw
    expect = expectations(shape)
    deadline = time.monotonic() + opts.discovery_timeout_s
    while True:
        if _finished(procs, opts):
            return None
        foreign = watch.poll(doubled_only=True)
        if foreign:  # another graph under our names: as in the run, stop, exit 3, no metrics
            timings['foreign_writers'] = watch.describe(foreign)
            return None
        gone = _early_exits(procs)
        if gone:
            return '; '.join(f'node {p.name} exited with code {p.returncode} before the graph '
                             f'was up:\n{p.log_tail()}' for p in gone[:3])
        missing = probe.missing_from_graph(**expect)
        if not missing:
            return None
        if time.monotonic() > deadline:
            more = f' (+{len(missing) - 12} more)' if len(missing) > 12 else ''
            return (f'the graph was not discovered within {opts.discovery_timeout_s:g} s; '
                    f'missing: {"; ".join(missing[:12])}{more}')
        mw.spin_once(probe, timeout_sec=POLL_S)
        for p in procs:
            p.sample_rss()


def _cpu(procs) -> float:
    """CPU seconds used by the live node processes so far (each process keeps its reading)."""
    total = 0.0
    for p in procs:
        used = p.cpu_s()
        if used is not None:
            p.cpu_used_s = used
        total += getattr(p, 'cpu_used_s', 0.0)
    return total


def _wait_for_end(procs, opts, cfg, probe, watch, timings) -> Optional[str]:
    """Wait for the simulator and the recorder to finish; ``None`` or the reason they did not."""
    import hlwnet_ros.middleware as mw
    finishers = _finishers(opts)
    limit = opts.run_timeout_s or 120.0 + 0.5 * cfg.n_steps
    deadline = time.monotonic() + limit
    last_rss = 0.0
    sim = next((p for p in procs if p.name == topics.SIM_NODE), None)
    recorder = next((p for p in procs if p.name == topics.RECORDER_NODE), None)
    while any(p.alive for p in procs if p.name in finishers):
        if sim is not None and sim.returncode not in (None, 0):
            timings['sim_lost'] = sim.returncode  # nothing steps on: stop at once
            return None
        if recorder is not None and recorder.returncode not in (None, 0):
            timings['recorder_lost'] = recorder.returncode  # nothing is measured: stop
            return None
        timings['cpu_at_end'] = _cpu(procs)  # the last reading while everyone lived
        foreign = watch.poll()
        if foreign:  # forged input would steer the run from here on: stop it
            timings['foreign_writers'] = watch.describe(foreign)
            return None
        if time.monotonic() > deadline:
            return f'the run did not finish within {limit:g} s'
        if time.monotonic() - last_rss > 1.0:
            for p in procs:
                p.sample_rss()
                p.sample_shared_memory()
            last_rss = time.monotonic()
        mw.spin_once(probe, timeout_sec=POLL_S)
    failed = [p for p in procs if p.name in finishers and p.returncode not in (0, None)]
    if failed:
        return '; '.join(f'{p.name} exited with code {p.returncode}:\n{p.log_tail()}'
                         for p in failed)
    return None


def _fail(procs, message) -> RunOutcome:
    stop_all(procs)
    return RunOutcome(EXIT_FAILED, None, message, procs)


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _outcome(cfg, opts, procs, timings, problem) -> RunOutcome:
    out = Path(opts.out_dir)
    summary = _read_json(out / 'summary.json')
    sim = _read_json(out / 'room_sim.json')
    nodes = {p.name: {'kind': p.executable, 'exit_code': p.returncode,
                      'stopped_by': p.stopped_by, 'peak_rss_mb': p.peak_rss_mb,
                      'peak_pss_mb': p.peak_pss_mb, 'peak_private_mb': p.peak_private_mb,
                      'run_cpu_s': run_cpu(p), 'log': str(p.log_path)} for p in procs}
    lost = dict((sim or {}).get('lost', {}))
    early = {p.name: p.returncode for p in procs if p.stopped_by is None
             and p.name not in (topics.SIM_NODE, topics.RECORDER_NODE, 'hlwnet_compose')}
    graph = {'mode': opts.mode, 'compose': opts.compose, 'processes': len(procs),
             'discovery_s': timings.get('discovery_s'), 'run_s': timings.get('run_s'),
             'startup_cpu_s': timings.get('startup_cpu_s'),
             'run_cpu_s': timings.get('run_cpu_s'),
             'lockstep_wall_s': (sim or {}).get('lockstep_wall_s'),
             'steps_per_s': (sim or {}).get('steps_per_s'), 'room_sim': sim,
             'nodes_lost': sorted(set(lost) | set(early)), 'nodes': nodes,
             'rss_mb_by_kind': rss_by_kind(procs), 'run_cpu_s_by_kind': cpu_by_kind(procs)}
    graph.update({key: (sim or {}).get(key) for key in MODE_KEYS})
    graph['middleware'] = _middleware()
    graph['signalling_delay_ms'] = opts.signalling_delay_s * 1e3
    graph['signalling_jitter_ms'] = opts.signalling_jitter_s * 1e3
    if 'sim_lost' in timings and not problem:
        from hlwnet_ros.graph import simulator_lost
        reason = (f'{topics.SIM_NODE} exited with code {timings["sim_lost"]} after '
                  f'{timings.get("run_s", 0.0):.1f} s of the run; no metrics')
        summary = simulator_lost.incomplete_summary(cfg, reason,
                                                    simulator_lost.bag_counts(out))
        graph['nodes_lost'] = [topics.SIM_NODE]
    if 'recorder_lost' in timings and not problem:
        from hlwnet_ros.graph import simulator_lost
        reason = (f'{topics.RECORDER_NODE} exited with code {timings["recorder_lost"]} after '
                  f'{timings.get("run_s", 0.0):.1f} s of the run; no metrics (its bag is not '
                  f'finalised: hlwnet bag recover {out} salvages its intact chunks)')
        summary = simulator_lost.incomplete_summary(cfg, reason)
        graph['nodes_lost'] = sorted(set(graph['nodes_lost']) | {topics.RECORDER_NODE})
        summary['graph'].update(graph)
        summary['dropped'] = {topics.SIM_NODE: (sim or {}).get('dropped')}
        (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
        return RunOutcome(EXIT_DEGRADED, summary, f'incomplete run: {reason}', procs)
    if 'foreign_writers' in timings and not problem:
        # from the foreign writer on, the input may be forged: no metrics, as without room_sim
        from hlwnet_ros.graph import simulator_lost
        summary = simulator_lost.incomplete_summary(cfg, timings['foreign_writers'],
                                                    simulator_lost.bag_counts(out))
        summary['graph'].update(graph)
        summary['graph']['foreign_writers'] = timings['foreign_writers']
        (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
        return RunOutcome(EXIT_DEGRADED, summary, timings['foreign_writers'], procs)
    if summary is None or problem:
        message = problem or 'the recorder wrote no summary.json'
        return RunOutcome(EXIT_FAILED, summary, message, procs)
    summary.setdefault('graph', {}).update(graph)
    summary.setdefault('dropped', {})[topics.SIM_NODE] = (sim or {}).get('dropped')
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    complete = summary['graph'].get('complete', False)
    # a node we stopped (SIGINT, then SIGTERM / SIGKILL if slow) ran to the end whatever
    # its exit code; one that ended by itself must have exited 0
    bad_exit = [p.name for p in procs if p.stopped_by is None and p.returncode != 0]
    if complete and not graph['nodes_lost'] and not bad_exit:
        return RunOutcome(EXIT_OK, summary, 'every node ran to the end', procs)
    reasons = []
    if graph['nodes_lost']:
        reasons.append(f'lost: {", ".join(graph["nodes_lost"])}')
    if bad_exit:
        reasons.append(f'non-zero exit: {", ".join(bad_exit)}')
    if not complete:
        reasons.append('the record is incomplete: '
                       + '; '.join(summary['graph'].get('missing', [])))
    return RunOutcome(EXIT_DEGRADED, summary, 'degraded run (' + '; '.join(reasons) + ')',
                      procs)
