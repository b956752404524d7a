"""The summary of a run whose simulator (``room_sim``) died: incomplete, and no metrics.

Without room_sim no step advances and nothing more is measured. The orchestrator notices
its exit at once (it polls its processes every 0.1 s, well within ``--step-timeout``),
stops the graph (the recorder's bag is finalised on the way out) and writes this summary
instead of the recorder's: every metric of ``hlwnet simulate``'s JSON is ``null`` (an
average over the steps before the kill would pass for the run's result), the config is
kept, ``graph.complete`` is false and ``graph.missing`` says why; the bag's per-topic
message counts are added, so ``hlwnet bag info`` still checks them.
"""

#: The metrics of ``hlwnet simulate``'s JSON (:func:`~hlwnet_ros.engine.trials.summarize`),
#: all ``null`` in an incomplete summary (a test keeps the list equal to summarize's keys).
METRIC_KEYS = ('throughput_mbps', 'throughput_ci95_mbps', 'per_ue_throughput_mbps',
               'satisfaction', 'handovers', 'handovers_per_ue_per_s', 'lb_executions_per_ue',
               'lb_executions_per_ue_per_s', 'mean_update_interval_s', 'decision_runtime_s')


def incomplete_summary(cfg, reason: str, bag_counts=None) -> dict:
    """The summary of a run that ended without its simulator.

    Args:
        cfg: the run's :class:`~hlwnet_ros.engine.run_config.RunConfig`.
        reason: what happened, for ``graph.missing``.
        bag_counts: ``{topic: messages}`` of the bag written so far, if it could be read.
    """
    from hlwnet_ros.engine.trials import code_version, trial_seeds
    config = cfg.to_dict()
    config['seeds'] = trial_seeds(cfg)
    config['version'] = code_version()
    summary = {key: None for key in METRIC_KEYS}
    summary.update({'trials': [], 'config': config,
                    'graph': {'complete': False, 'missing': [reason], 'metrics': None}})
    if bag_counts is not None:
        summary['messages'] = sum(bag_counts.values())
        summary['messages_by_topic'] = dict(sorted(bag_counts.items()))
    return summary


def bag_counts(folder):
    """``{topic: messages}`` of the (finalised) bag in ``folder``, or None."""
    from hlwnet_ros.bags.reader import BagReader
    from hlwnet_ros.errors import BagError
    try:
        with BagReader(folder) as bag:
            return {t.name: t.count for t in bag.topics()}
    except BagError:
        return None
