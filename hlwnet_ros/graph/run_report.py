"""The run's report: CPU and memory per node kind, and the table ``hlwnet run`` prints.

Read from the :class:`~hlwnet_ros.graph.launcher.NodeProcess` objects of a finished run
(their peak RSS, PSS, private memory and CPU readings), so the orchestrator only collects.
"""

from typing import Optional


def run_cpu(p) -> Optional[float]:
    """CPU seconds a node used from the start of the run (``None``: not measured)."""
    if not hasattr(p, 'cpu_at_start_s'):
        return None
    return getattr(p, 'cpu_used_s', 0.0) - p.cpu_at_start_s


def cpu_by_kind(procs) -> dict:
    """``{kind: CPU seconds of the lockstep phase, summed over the kind's processes}``."""
    out = {}
    for p in procs:
        used = run_cpu(p)
        if used is not None:
            out[p.executable] = out.get(p.executable, 0.0) + used
    return out


def rss_by_kind(procs) -> dict:
    """``{kind: {'count', 'max_mb', 'median_mb', 'max_pss_mb', 'max_private_mb'}}``.

    Peak RSS of the processes of each kind, and their peak PSS and private memory (``None``
    where ``/proc/<pid>/smaps_rollup`` was not read).
    """
    import statistics
    kinds = {}
    for p in procs:
        if p.peak_rss_mb is not None:
            kinds.setdefault(p.executable, []).append(p)
    out = {}
    for kind, group in sorted(kinds.items()):
        rss = [p.peak_rss_mb for p in group]
        pss = [p.peak_pss_mb for p in group if p.peak_pss_mb is not None]
        private = [p.peak_private_mb for p in group if p.peak_private_mb is not None]
        out[kind] = {'count': len(rss), 'max_mb': max(rss), 'median_mb': statistics.median(rss),
                     'max_pss_mb': max(pss, default=None),
                     'max_private_mb': max(private, default=None)}
    return out


def format_table(outcome) -> str:
    """The node table and the run's metrics, for the terminal."""
    lines = [f'{"node kind":<18} {"count":>5} {"exit codes":<16} {"peak RSS MB":>12} '
             f'{"private MB":>11}']
    by_kind = {}
    for p in outcome.processes:
        by_kind.setdefault(p.executable, []).append(p)
    for kind, procs in by_kind.items():
        codes = sorted({str(p.returncode) for p in procs})
        rss = [p.peak_rss_mb for p in procs if p.peak_rss_mb is not None]
        # private: what one more such node costs (RSS counts the libraries all of them share)
        private = [p.peak_private_mb for p in procs if p.peak_private_mb is not None]
        lines.append(f'{kind:<18} {len(procs):>5} {",".join(codes):<16} '
                     f'{max(rss) if rss else float("nan"):>12.1f} '
                     f'{max(private) if private else float("nan"):>11.1f}')
    s = outcome.summary
    if s is not None and s.get('throughput_mbps') is None:  # incomplete: no metrics
        lines += ['', f"no metrics: {'; '.join(s.get('graph', {}).get('missing', []))}"]
    elif s is not None:
        from hlwnet_ros.cli.simulate import format_summary
        g = s.get('graph', {})
        lines += ['', format_summary(s)]
        if g.get('lockstep_wall_s') is not None:
            lines.append(f"graph         discovery {g['discovery_s']:.1f} s, {g['mode']} "
                         f"{g['lockstep_wall_s']:.1f} s ({g['steps_per_s']:.0f} steps/s); "
                         f"lost: {', '.join(g['nodes_lost']) or 'none'}")
        if g.get('middleware'):
            m = g['middleware']
            lines.append(f"middleware    {m['backend']} (rmw {m['rmw']}; ROS {m['ros_distro']})")
        if g.get('mode') == 'realtime' and g.get('rtf_achieved') is not None:
            lines.append(f"realtime      rtf target {g['rtf_target']:g}, achieved "
                         f"{g['rtf_achieved']:.3f}; late steps {g['late_steps']} "
                         f"({100 * g['late_step_fraction']:.1f} %); UE steps skipped "
                         f"{g['ue_steps_skipped']}")
        if g.get('signalling_delay_ms'):
            e2e = s.get('signalling_latency_ms', {}).get('end_to_end', {})
            sim = s.get('signalling_latency_sim_ms', {}).get('end_to_end', {})
            lines.append(f"signalling    delay {g['signalling_delay_ms']:g} ms "
                         f"(+/- {g['signalling_jitter_ms']:g}); handover end-to-end p50 "
                         f"{e2e.get('p50', 0):.1f} ms wall, {sim.get('p50', 0):.1f} ms sim")
    return '\n'.join(lines)
