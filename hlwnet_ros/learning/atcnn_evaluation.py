"""``hlwnet evaluate atcnn``: the shipped ATCNN against GT on fresh random snapshots.

Keys of the result:

* ``agreement``: fraction of UEs where ATCNN picks GT's host AP;
* ``gt_self_agreement``: the same between two GT runs with different seeds on the same
  snapshots (GT is randomised, so this caps any learner);
* ``throughput_ratio``: sum of the network throughput with ATCNN deciding every UE divided by
  GT's (the scenario's allocation, equal share for ji2024);
* ``sss_throughput_ratio``: the same for SSS, for context;
* ``per_ues``: those keys by N_u bins ``"10-19"``, ..., ``"90-100"``.

GT runs with ``N_f`` = all APs, as for the training labels. Snapshot ``k`` draws from
``SeedSequence([EVAL_TAG, seed, k])``, a stream disjoint from the dataset's shards.
"""

import numpy as np

from hlwnet_ros.errors import ConfigError
from hlwnet_ros.learning.atcnn_dataset import check_ues_range, draw_snapshot, gt_labels

#: Separates the evaluation streams from the dataset streams of the same seed.
EVAL_TAG = 0xE7A1


def ues_bin(n_ues: int) -> str:
    """The N_u bin label: ``"10-19"``, ..., ``"80-89"``, ``"90-100"`` (and ``"2-9"``)."""
    if n_ues < 10:
        return '2-9'
    lo = min(n_ues // 10 * 10, 90)
    return f'{lo}-{lo + 9 if lo < 90 else 100}'


def evaluate_snapshot(sc, model, channel, seed: int, k: int, ues_range) -> dict:
    """Per-snapshot counts and throughputs of ATCNN, GT (two seeds) and SSS."""
    from hlwnet_ros.network.allocation import ue_throughput
    from hlwnet_ros.physics.capacity import capacity_mbps

    scene, gt_a, gt_b = (np.random.default_rng(s) for s in
                         np.random.SeedSequence([EVAL_TAG, seed, k]).spawn(3))
    _, sinr, rates = draw_snapshot(sc, channel, ues_range, scene)
    cap = capacity_mbps(sinr, sc)
    gt = gt_labels(sc, sinr, rates, gt_a)
    gt_again = gt_labels(sc, sinr, rates, gt_b)
    ours = model.decide_all(sinr, rates)
    sss = np.argmax(sinr, axis=1)
    thr = {name: float(ue_throughput(assoc, cap, rates, sc).sum())
           for name, assoc in (('gt', gt), ('atcnn', ours), ('sss', sss))}
    return {'ues': len(rates), 'agree': int((ours == gt).sum()),
            'gt_agree': int((gt_again == gt).sum()), **thr}


def summarise(rows) -> dict:
    """The evaluation keys over a list of :func:`evaluate_snapshot` rows."""
    ues = sum(r['ues'] for r in rows)
    gt_thr = sum(r['gt'] for r in rows)
    return {'agreement': sum(r['agree'] for r in rows) / ues,
            'gt_self_agreement': sum(r['gt_agree'] for r in rows) / ues,
            'throughput_ratio': sum(r['atcnn'] for r in rows) / gt_thr,
            'sss_throughput_ratio': sum(r['sss'] for r in rows) / gt_thr,
            'snapshots': len(rows), 'samples': ues}


def evaluate(sc, model, *, snapshots: int, seed: int, ues_range=(10, 100),
             progress: bool = True) -> dict:
    """Evaluate ``model`` (:class:`AtcnnModel`) on ``snapshots`` fresh snapshots."""
    from tqdm import tqdm

    from hlwnet_ros.physics.channel import make_channel

    if snapshots < 1:
        raise ConfigError(f'--snapshots must be >= 1, got {snapshots}')
    check_ues_range(ues_range)
    channel = make_channel(sc)
    rows = [evaluate_snapshot(sc, model, channel, seed, k, ues_range)
            for k in tqdm(range(snapshots), desc='evaluate atcnn', unit='snapshot',
                          disable=not progress)]
    out = summarise(rows)
    bins = sorted({ues_bin(r['ues']) for r in rows}, key=lambda b: int(b.split('-')[0]))
    out['per_ues'] = {b: summarise([r for r in rows if ues_bin(r['ues']) == b]) for b in bins}
    out['done'] = done_criterion(out)
    return out


def done_criterion(result: dict) -> dict:
    """The acceptance test: agreement >= min(0.65, 0.9 x self-agreement), ratio >= 0.90."""
    need = min(0.65, 0.9 * result['gt_self_agreement'])
    return {'agreement_needed': need, 'agreement_ok': result['agreement'] >= need,
            'throughput_ratio_ok': result['throughput_ratio'] >= 0.90}
