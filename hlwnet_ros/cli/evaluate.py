"""``hlwnet evaluate atcnn|msnn``: check a trained model against its label generator.

Example::

    hlwnet evaluate atcnn --snapshots 2000 --seed 7 --json atcnn_eval.json
"""

import json

from hlwnet_ros.cli.dataset import add_msnn_subcommand, add_scenario_arguments

DESCRIPTION = (
    'Evaluate a trained model on fresh data. `atcnn`: random static snapshots; reports the '
    'agreement with GT (N_f = all APs), GT\'s own agreement between two seeds (the cap for '
    'any learner), the throughput ratio ATCNN / GT (and SSS / GT), each also per N_u bin.')


def add_parser(subparsers):
    """Register ``evaluate`` with the sub-commands ``atcnn`` and ``msnn``."""
    p = subparsers.add_parser('evaluate', help='evaluate a trained model (atcnn, msnn)',
                              description=DESCRIPTION)
    kinds = p.add_subparsers(dest='evaluate_kind', metavar='KIND', title='models')
    a = kinds.add_parser(
        'atcnn', help='ATCNN vs GT on fresh static snapshots',
        description='ATCNN decides every UE of fresh random snapshots; compared with GT '
                    '(agreement, throughput ratio) and with GT under another seed.')
    add_scenario_arguments(a)
    a.add_argument('--model', metavar='FILE.npz',
                   help='model file (default: the shipped model of the scenario preset)')
    a.add_argument('--snapshots', type=int, default=2000, help='snapshots (default: 2000)')
    a.add_argument('--seed', type=int, default=0, help='evaluation seed (default: 0)')
    a.add_argument('--ues-min', type=int, default=10, help='fewest UEs (default: 10)')
    a.add_argument('--ues-max', type=int, default=100, help='most UEs, <= 100 (default: 100)')
    a.add_argument('--json', metavar='OUT', help='write the result as JSON to OUT')
    a.add_argument('--card', metavar='FILE.md', nargs='?', const='',
                   help='write the result into the evaluation section of a model card '
                        '(default with no value: the card beside the model)')
    a.add_argument('--quiet', action='store_true', help='no progress bar and no summary')
    a.set_defaults(func=run_atcnn)
    add_msnn_subcommand(kinds, 'msnn_evaluation', 'add_evaluate_arguments', 'run_evaluate',
                        'evaluate the MSNNs against their labels')


def run_atcnn(args) -> int:
    """Evaluate the ATCNN and print/write the result."""
    from hlwnet_ros.cli.dataset import scenario_from_args
    from hlwnet_ros.learning.atcnn_evaluation import evaluate
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel

    sc = scenario_from_args(args)
    model = AtcnnModel.load(args.model, sc)
    result = evaluate(sc, model, snapshots=args.snapshots, seed=args.seed,
                      ues_range=(args.ues_min, args.ues_max), progress=not args.quiet)
    result['model'] = str(model.path)
    result['seed'] = args.seed
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(result, fh, indent=2)
    if args.card is not None:
        from hlwnet_ros.cli.train import command_line
        from hlwnet_ros.learning import atcnn_card
        card = args.card or atcnn_card.card_path(model.path)
        atcnn_card.update_evaluation(card, result, command_line())
    if not args.quiet:
        print(f'agreement {result["agreement"]:.4f}  gt_self_agreement '
              f'{result["gt_self_agreement"]:.4f}  throughput_ratio '
              f'{result["throughput_ratio"]:.4f}  (sss {result["sss_throughput_ratio"]:.4f})')
        for name, row in result['per_ues'].items():
            print(f'  N_u {name:>6}: agreement {row["agreement"]:.4f}  self '
                  f'{row["gt_self_agreement"]:.4f}  ratio {row["throughput_ratio"]:.4f}')
    return 0
