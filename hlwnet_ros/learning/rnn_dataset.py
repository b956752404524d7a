"""RNN interval samples: each MSNN label with the UE's last 10 steps as a feature window.

The RNN baseline (MODEL.md §8.4, the authors' ``call_function_RNN``) reads a window of
:data:`WINDOW` = 10 steps (10 ms each) of [SINR to the host (dB), movement angle theta
(rad), speed (m/s)] ending at the update instant, and outputs the interval. The labels are
exactly the MSNN labels (:mod:`msnn_dataset`), so RNN and MSNN learn the same targets; one
RNN serves every AP type (the paper's footnote: splitting by type would break the
sequences).

The window is *reconstructed* from the UE's state at the update instant: its positions
over the last 90 ms at its current velocity (clipped into the room), the SINR to the host
chosen at that instant at each of them, the angle and the speed. The engine's policies see
only the current state, so the same reconstruction serves training and inference
(:func:`~hlwnet_ros.learning.rnn_inference.window_features`); under random waypoint and
random walk it is the true history except within 90 ms after a turn. The authors' window
held the true history against the per-step ideal host.

:func:`build_windows` replays each labelled trace's mobility (same seeds as
``msnn_dataset.label_trace``) to recover the positions and velocities at every t0 and
checks the replay against the stored SINR.
"""

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning.rnn_inference import FEATURES, WINDOW, window_features

#: Largest |stored - replayed| SINR (dB) accepted when replaying a labelled trace.
REPLAY_TOLERANCE_DB = 1e-6


def labels_scenario(meta: dict):
    """The scenario a label dataset was made for (preset by name, checked by hash)."""
    from hlwnet_ros.scenario import PRESETS
    name = meta.get('scenario_name')
    if name not in PRESETS or PRESETS[name].physics_hash() != meta.get('scenario_hash'):
        raise ConfigError(f'--data: labels made for scenario {name!r} (hash '
                          f'{meta.get("scenario_hash")}) that is not a preset; only preset '
                          'scenarios can be replayed')
    return PRESETS[name]


def replay_states(meta: dict, trace: int, steps) -> dict:
    """``{step: (positions, velocities)}`` of trace ``trace`` at the given steps."""
    from hlwnet_ros.mobility import make_mobility
    settings = meta['settings']
    sc = labels_scenario(meta).replace(rwp_speed='per-leg')
    rng = np.random.default_rng(np.random.SeedSequence([meta['seed'], int(trace)]).spawn(2)[0])
    mobility = make_mobility('rwp', sc, settings['n_ues'], rng,
                             speed_range=tuple(settings['speed_range']))
    wanted = sorted(set(int(s) for s in steps))
    out = {}
    for s in range(wanted[-1] + 1):
        if s in wanted:
            out[s] = (np.array(mobility.positions, dtype=float),
                      np.array(mobility.velocities, dtype=float))
        mobility.step()
    return out


def build_windows(data: dict, meta: dict, channel=None) -> dict:
    """RNN samples of an MSNN label dataset: ``x`` (N, W, 3), ``label_s``, ``ap_type``, ``trace``.

    Raises:
        ConfigError: the dataset cannot be replayed (non-preset scenario, or the replayed
            SINR does not match the stored one: the labels come from other code).
    """
    from hlwnet_ros.physics.channel import make_channel
    from hlwnet_ros.physics.geometry import ap_positions
    sc = labels_scenario(meta).replace(rwp_speed='per-leg')
    channel = channel if channel is not None else make_channel(sc)
    ap_xy = ap_positions(sc)[:, :2]
    step_s = sc.step_s
    x = np.empty((len(data['label_s']), WINDOW, len(FEATURES)))
    for trace in np.unique(data['trace']):
        rows = np.flatnonzero(data['trace'] == trace)
        steps = np.rint(data['t0_s'][rows] / step_s).astype(np.int64)
        states = replay_states(meta, trace, steps)
        for step in np.unique(steps):
            sel = rows[steps == step]
            pos, vel = states[int(step)]
            ues = data['ue'][sel].astype(np.int64)
            hosts = data['host'][sel].astype(np.int64)
            x[sel] = window_features(channel, pos[ues], vel[ues], hosts, ap_xy, sc)
            _check_replay(x[sel, -1, 0], data['sinr_db'][sel], trace, step)
    return {'x': x, 'label_s': np.asarray(data['label_s'], dtype=float),
            'ap_type': np.asarray(data['ap_type']), 'trace': np.asarray(data['trace'])}


def _check_replay(replayed, stored, trace, step) -> None:
    if np.max(np.abs(replayed - np.asarray(stored, dtype=float))) > REPLAY_TOLERANCE_DB:
        raise ConfigError(f'--data: replaying trace {trace} at step {step} does not give the '
                          'stored SINR; the labels were made by other code or settings')
