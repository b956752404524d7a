"""The report of ``gap-decomposition``: the figure and the Markdown of its document.

:mod:`.gap_decomposition` computes the document; this module only draws and writes it.
"""

from pathlib import Path


def write_extra(out_dir, doc: dict) -> list:
    """The figure (one panel per v-bar) and the Markdown with every table; their paths."""
    out_dir = Path(out_dir)
    png, md = out_dir / f'{doc["name"]}.png', out_dir / f'{doc["name"]}.md'
    write_figure(png, doc)
    md.write_text(markdown(doc), encoding='utf-8')
    return [png, md]


#: Colour of each oracle criterion in the figure (GT-host curves: the same, dotted, faint).
_COLOURS = {'paper': 'C0', 'ji2024': 'C1', 'network': 'C4'}


def write_figure(path, doc: dict) -> None:
    """Gap vs mean interval: frontier, oracle curves, MS-ATCNN points, one panel per v."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    speeds = list(doc['frontier'])
    fig, axes = plt.subplots(1, max(1, len(speeds)), figsize=(3.2 * max(1, len(speeds)), 3.8),
                             sharey=True, squeeze=False)
    for ax, v in zip(axes[0], speeds):
        pts = doc['frontier'][v]
        ax.plot([p['interval_ms'] for p in pts], [p['gap_atcnn_pct'] for p in pts], 'k-o',
                markersize=3, label='frontier (ATCNN@T)')
        for c, colour in _COLOURS.items():
            curve = sorted((p['interval_ms'], p['gap_atcnn_pct'], p['gap_gt_pct'])
                           for p in doc['oracle'][c][v] if p['interval_ms'] is not None)
            if curve:
                x, ya, yg = zip(*curve)
                ax.plot(x, ya, '--', color=colour, marker='.', label=f'oracle {c}')
                ax.plot(x, yg, ':', color=colour, marker='x', markersize=3, alpha=0.45,
                        label=f'oracle {c}, GT host')
            free = sorted((p['interval_ms'], p['gap_atcnn_pct'])
                          for p in doc.get('oracle_uncapped', {}).get(c, {}).get(v, [])
                          if p['interval_ms'] is not None)
            if free:
                x, ya = zip(*free)
                ax.plot(x, ya, '-.', color=colour, linewidth=0.8, alpha=0.7,
                        label=f'oracle {c}, no cap')
        for c, marker in (('paper', 'o'), ('ji2024', 's')):
            p = doc['msnn'][c][v]
            ax.plot(p['interval_ms'], p['gap_atcnn_pct'], marker, color='C3', markersize=7,
                    label=f'MS-ATCNN ({c} MSNN)')
            ax.plot(p['interval_ms'], p['gap_gt_pct'], marker, color='C3', markersize=7,
                    markerfacecolor='none', label=f'{c} MSNN schedule, GT host')
        target = doc['ceiling'][v]['table_iii_ms']
        if target:
            ax.axvline(target, color='grey', linewidth=0.8, label='Table III')
        ax.axhline(0.0, color='grey', linewidth=0.5)
        ax.set_xscale('log')
        ax.set_title(f'v = {v} m/s', fontsize=9)
        ax.set_xlabel('mean update interval (ms)', fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel('gap to ATCNN@10ms (%)')
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=6, loc='lower center', ncol=6)
    fig.suptitle(doc['title'], fontsize=9)
    fig.tight_layout(rect=(0, 0.16, 1, 0.95))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _f(value, digits: int = 1) -> str:
    return '-' if value is None else f'{value:.{digits}f}'


def markdown(doc: dict) -> str:
    """Every table of the document, with what each number means."""
    pop = doc['population']
    speeds = list(doc['frontier'])
    lines = [f'# {doc["name"]}: {doc["title"]}', '',
             f'Population: {pop["runs"]} runs of gap-cdf\'s draws (seeds {pop["seeds"][0]}..'
             f'{pop["seeds"][-1]}, N_u {pop["ues_range"][0]}..{pop["ues_range"][1]}, runs per '
             f'v: {pop["per_speed"]}), {doc["config"]["duration_s"]:g} s each. Gaps are per '
             'run against ATCNN@10ms on the same trace, mean over the runs of each v; '
             'intervals are pooled over updates.', '']
    lines += ['## Frontier: ATCNN (and GT) at a fixed interval', '',
              '| v (m/s) | ' + ' | '.join(f'{ms} ms' for ms in doc['intervals_ms']) + ' |',
              '|---|' + '---|' * len(doc['intervals_ms'])]
    for v in speeds:
        lines.append(f'| {v} | ' + ' | '.join(
            f'{_f(p["gap_atcnn_pct"])} ({_f(p["gap_gt_pct"])})' for p in doc['frontier'][v])
            + ' |')
    lines += ['', 'Gap % with ATCNN hosts (with GT hosts in brackets).', '',
              '## Oracle intervals', '',
              'Mean interval ms / gap % (ATCNN host) / gap % (GT host, same updates) per '
              'criterion and dG; dG 0, 0.5 %, 20 %, 30 % and 50 % only extend the curves.', '',
              '| criterion | dG | ' + ' | '.join(f'{v} m/s' for v in speeds) + ' |',
              '|---|---|' + '---|' * len(speeds)]
    for c, curves in doc['oracle'].items():
        for i, dg in enumerate(doc['degradations']):
            cells = [f'{_f(curves[v][i]["interval_ms"], 0)} / '
                     f'{_f(curves[v][i]["gap_atcnn_pct"])} / {_f(curves[v][i]["gap_gt_pct"])}'
                     for v in speeds]
            lines.append(f'| {c} | {100 * dg:g} % | ' + ' | '.join(cells) + ' |')
    lines += _uncapped_md(doc, speeds)
    lines += ['', '## Ceiling at Table III\'s intervals', '',
              'Each oracle curve read at Table III\'s mean interval (linear; - = outside the '
              'swept range); frontier = ATCNN at that fixed interval; hull = the lower convex '
              'hull of every frontier and oracle point there (optimistic: it assumes mixing two '
              'schedules across UEs lands on the line between them).', '',
              '| v (m/s) | Table III ms | paper | ji2024 | network | best (ceiling) | best, GT '
              'host | frontier | hull (optimistic) |', '|---|---|---|---|---|---|---|---|---|']
    for v in speeds:
        ce = doc['ceiling'][v]
        gt = [ce[f'{c}_gt_host'] for c in doc['oracle'] if ce.get(f'{c}_gt_host') is not None]
        lines.append(f'| {v} | {ce["table_iii_ms"] or "-"} | {_f(ce["paper"])} | '
                     f'{_f(ce["ji2024"])} | {_f(ce["network"])} | {_f(ce["best"])} | '
                     f'{_f(min(gt) if gt else None)} | {_f(ce["frontier"])} | '
                     f'{_f(ce["hull"])} |')
    lines += ['', '## MS-ATCNN with the shipped MSNNs', '',
              '| MSNN | v (m/s) | interval ms | gap % (replay) | gap % (engine) | gap % with '
              'GT host |', '|---|---|---|---|---|---|']
    for c, points in doc['msnn'].items():
        for v in speeds:
            p, m = points[v], doc['measured_gap_pct'][c][v]
            engine = '-' if not m else (f'{_f(m["gap_pct"])}' + (
                '' if m['runs'] == m['of_runs'] else f' ({m["runs"]} runs)'))
            lines.append(f'| {c} | {v} | {_f(p["interval_ms"], 0)} | {_f(p["gap_atcnn_pct"])}'
                         f' | {engine} | {_f(p["gap_gt_pct"])} |')
    fid = doc.get('engine_fidelity', {})
    lines += ['', 'Replay vs engine, largest difference over the runs: ' + '; '.join(
        f'{c}: {_f(f["max_abs_mbps"], 6)} Mbps, {_f(f["max_abs_interval_ms"], 6)} ms'
        for c, f in fid.items() if f) + '.', '']
    lines += _chain_md(doc)
    lines += _bins_md(doc)
    lines += _ranking_md(doc)
    lines += ['## How it is computed', '', METHOD, '']
    return '\n'.join(lines).rstrip() + '\n'


#: The method note of the Markdown (what is exact and what is approximated).
METHOD = (
    'Each run is recorded once (world, ATCNN@10ms hosts and GT hosts at every step, 2.01 s '
    'past the end) and every schedule is evaluated on that recording with equal time '
    'shares; ATCNN@T evaluated this way equals the engine to the last bit, and so does '
    'MS-ATCNN wherever ATCNN\'s batched pass (the replay\'s) and its one-target pass (the '
    'engine\'s MS-ATCNN) pick the same host (tests check both; the table above shows the '
    'largest difference on these runs). The oracle gives '
    'a UE, at each of its updates, its label at that instant: the longest T <= 2 s (10 ms '
    'grid, rule max) for which holding ATCNN\'s host keeps it within dG (the uncapped '
    'variant: T up to the run\'s length, recorded that far past the end). The one '
    'approximation: a label looks ahead against ATCNN@10ms, not against what the other UEs '
    'do in the oracle run itself (paper: everyone else at ATCNN@10ms; ji2024 and network: '
    'everyone frozen at t0); the schedule it yields is then evaluated exactly. The oracle '
    'host keeps those update steps and takes GT\'s host (GT solved on each step\'s snapshot '
    'with the trial\'s policy generator) instead of ATCNN\'s. The chain is a 2 x 2 of '
    'schedule {oracle, MSNN} x host {GT, ATCNN} at the MSNN\'s mean interval, the oracle '
    'cells read on the criterion with the smallest gap there: (a) + (a2) is the oracle with '
    'GT hosts, (b) the MSNN schedule against it with GT hosts, (c) ATCNN against GT on the '
    'oracle schedule, (d) the rest (b and c measured at the other level differ from these by '
    'd). The sum is the replayed MS-ATCNN gap; the measured gap is the engine\'s.')


def _chain_md(doc) -> list:
    lines = ['## The chain', '']
    for c, ch in doc['chain'].items():
        if ch is None:
            continue
        head = (f'{c} MSNN at {ch["speed_mps"]:g} m/s, mean interval '
                f'{_f(ch["interval_ms"], 0)} ms; measured gap ({ch["measured_by"]}) '
                f'{_f(ch["measured_gap_pct"], 2)} %, replayed {_f(ch["replayed_gap_pct"], 2)} %')
        if 'parts' not in ch:
            lines += [f'- {head}: {ch.get("missing")}', '']
            continue
        p = ch['parts']
        lines += [f'**{head}** (oracle read on criterion `{ch["oracle_criterion"]}`)', '',
                  '| part | pp |', '|---|---|',
                  f'| (a) frontier: ATCNN at the fixed interval | {_f(p["a_frontier"], 2)} |',
                  f'| (a2) oracle schedule with GT host vs the frontier | '
                  f'{_f(p["a2_oracle_gt_host_vs_frontier"], 2)} |',
                  f'| (b) schedule: MSNN vs oracle (GT host) | '
                  f'{_f(p["b_schedule_msnn_vs_oracle"], 2)} |',
                  f'| (c) host: ATCNN vs GT (oracle schedule) | '
                  f'{_f(p["c_host_atcnn_vs_gt"], 2)} |',
                  f'| (d) interaction | {_f(p["d_interaction"], 2)} |',
                  f'| sum | {_f(ch["sum_pct"], 2)} |',
                  f'| measured gap | {_f(ch["measured_gap_pct"], 2)} |', '',
                  f'Read at the other level: schedule with ATCNN host (b + d) '
                  f'{_f(ch["schedule_at_atcnn_host"], 2)} pp, host on the MSNN schedule (c + d)'
                  f' {_f(ch["host_on_msnn_schedule"], 2)} pp; |sum - measured| = '
                  f'{_f(ch["closure_pp"], 2)} pp.', '']
    return lines


def _bins_md(doc) -> list:
    lines = ['## The MSNNs against their labels', '',
             'At every MS-ATCNN update: the MSNN\'s interval and the labels (dG = 5 %, 2 s cap)'
             ' of the same UE at the same instant by each criterion; mean s (fraction at the '
             '2 s cap).', '']
    for c, rows in doc['msnn_vs_labels'].items():
        lines += [f'**{c} MSNN** (its own labels: `{c}`)', '',
                  '| type | speed m/s | n | MSNN | paper label | ji2024 label | network label |',
                  '|---|---|---|---|---|---|---|']
        for r in rows:
            cap = r['at_cap']
            lines.append(
                f'| {r["type"]} | {r["speed_mps"][0]:g}-{r["speed_mps"][1]:g} | {r["n"]} | '
                f'{_f(r["predicted_s"], 2)} ({_f(cap["predicted"], 2)}) | '
                f'{_f(r["label_paper_s"], 2)} ({_f(cap["paper"], 2)}) | '
                f'{_f(r["label_ji2024_s"], 2)} ({_f(cap["ji2024"], 2)}) | '
                f'{_f(r["label_network_s"], 2)} ({_f(cap["network"], 2)}) |')
        lines.append('')
    return lines


def _ranking_md(doc) -> list:
    lines = ['## Candidates ranked by the oracle (issue item 8)', '',
             'c = max(largest |interval / Table III - 1| / 25 %, mean gap / 5 %) of the oracle'
             ' itself (a perfect MSNN of those labels); c <= 1 meets both gates. Cap: the '
             'paper\'s 2 s, or none (T up to the run\'s length).', '',
             '| rank | criterion | dG | cap | mean gap % | worst interval deviation | c | '
             'mean interval ms per v |', '|---|---|---|---|---|---|---|---|']
    for i, r in enumerate(doc['ranking'], 1):
        cap = 'none' if r.get('cap_s') is None else f'{r["cap_s"]:g} s'
        per_v = ' / '.join(_f(ms, 0) for ms in r['interval_ms'].values())
        lines.append(f'| {i} | {r["criterion"]} | {100 * r["degradation"]:g} % | {cap} | '
                     f'{_f(r["mean_gap_pct"], 2)} | {_f(r["worst_interval_deviation"], 2)} | '
                     f'{_f(r["c"], 2)} | {per_v} |')
    return lines + ['']


def _uncapped_md(doc, speeds) -> list:
    """The oracle table without the 2 s cap (T up to the run's length)."""
    uncapped = doc.get('oracle_uncapped')
    if not uncapped:
        return []
    lines = ['', '## Oracle intervals without the 2 s cap', '',
             'The same labels with T up to the run\'s length: mean interval ms / gap % (ATCNN '
             'host) / gap % (GT host).', '',
             '| criterion | dG | ' + ' | '.join(f'{v} m/s' for v in speeds) + ' |',
             '|---|---|' + '---|' * len(speeds)]
    for c, curves in uncapped.items():
        for i, dg in enumerate(doc['degradations']):
            cells = [f'{_f(curves[v][i]["interval_ms"], 0)} / '
                     f'{_f(curves[v][i]["gap_atcnn_pct"])} / {_f(curves[v][i]["gap_gt_pct"])}'
                     for v in speeds]
            lines.append(f'| {c} | {100 * dg:g} % | ' + ' | '.join(cells) + ' |')
    return lines
