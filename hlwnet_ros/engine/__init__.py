"""The simulation engine: run configuration, world, scheduler, metrics, trials and traces.

``simulate(cfg) -> dict`` is ``hlwnet simulate``; ``run_trial(cfg, seed)`` runs one seed;
:class:`~hlwnet_ros.engine.simulation.TrialRunner` performs one step at a time in the order
documented in :mod:`hlwnet_ros.engine.simulation` (what the node graph must reproduce).

Names are imported lazily, so ``import hlwnet_ros.engine.run_config`` stays light.
"""

import importlib

_EXPORTS = {
    'RunConfig': 'run_config',
    'World': 'world',
    'WorldState': 'world',
    'trial_generators': 'world',
    'Scheduler': 'scheduler',
    'Association': 'association',
    'ObservationBuilder': 'observation',
    'Metrics': 'metrics',
    'TrialResult': 'metrics',
    'TrialRunner': 'simulation',
    'run_trial': 'simulation',
    'run_trials': 'trials',
    'simulate': 'trials',
    'summarize': 'trials',
    'write_trace': 'trace',
    'read_trace': 'trace',
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    """Import an exported name from its module on first use."""
    if name not in _EXPORTS:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    module = importlib.import_module(f'{__name__}.{_EXPORTS[name]}')
    return getattr(module, name)
