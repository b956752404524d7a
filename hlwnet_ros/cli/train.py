"""``hlwnet train atcnn|msnn``: train a model and export it as a ``.npz`` model file.

Example::

    hlwnet train atcnn --data data/atcnn_ji2024 --out hlwnet_ros/models/atcnn_ji2024.npz
"""

import shlex
import sys

from hlwnet_ros.cli.dataset import add_msnn_subcommand

DESCRIPTION = (
    'Train a learned policy in torch and export weights, normalisation constants and '
    'metadata (dataset seed and size, metrics, scenario hash, git commit) to one .npz file. '
    '`atcnn`: Adam on the cross-entropy against the GT host of each target UE, early stop on '
    'the validation loss; per-epoch losses and accuracies go to a CSV and a PNG curve.')


def add_parser(subparsers):
    """Register ``train`` with the sub-commands ``atcnn`` and ``msnn``."""
    p = subparsers.add_parser('train', help='train a model (atcnn, msnn)',
                              description=DESCRIPTION)
    kinds = p.add_subparsers(dest='train_kind', metavar='KIND', title='models')
    a = kinds.add_parser(
        'atcnn', help='train the ATCNN on a `hlwnet dataset atcnn` folder',
        description='Train the ATCNN (MODEL.md §6.4) on GT-labelled snapshots; the mirror '
                    'mapping and normalisation are applied as batches are drawn.')
    a.add_argument('--data', required=True, metavar='DIR', help='dataset folder')
    a.add_argument('--out', metavar='FILE.npz',
                   help='model file (default: hlwnet_ros/models/atcnn_<scenario>.npz)')
    a.add_argument('--log', metavar='PREFIX',
                   help='CSV/PNG log path prefix (default: beside --out, *_train.csv/png)')
    a.add_argument('--epochs', type=int, default=50, help='maximum epochs (default: 50)')
    a.add_argument('--batch-size', type=int, default=256, help='batch size (default: 256)')
    a.add_argument('--lr', type=float, default=5e-4, help='Adam learning rate (default: 5e-4)')
    a.add_argument('--weight-decay', type=float, default=1e-3,
                   help='Adam weight decay (default: 1e-3)')
    a.add_argument('--val-fraction', type=float, default=0.1,
                   help='fraction of snapshots held out for validation (default: 0.1)')
    a.add_argument('--patience', type=int, default=4,
                   help='early stop after this many epochs without a better validation '
                        'accuracy (default: 4)')
    a.add_argument('--seed', type=int, default=0, help='training seed (default: 0)')
    a.add_argument('--threads', type=int, default=2, help='torch CPU threads (default: 2)')
    a.add_argument('--limit', type=int, metavar='SNAPSHOTS',
                   help='use only the first SNAPSHOTS snapshots of the dataset')
    a.add_argument('--no-shuffle', action='store_true',
                   help='keep the condition UEs in index order in training batches (default: '
                        'a random order per sample, an augmentation)')
    a.add_argument('--quiet', action='store_true', help='no progress output')
    a.set_defaults(func=run_atcnn)
    add_msnn_subcommand(kinds, 'train_msnn', 'add_train_arguments', 'run_train',
                        'train the per-AP-type MSNNs')


def command_line() -> str:
    """The command as typed (for model cards)."""
    return 'hlwnet ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])


def run_atcnn(args) -> int:
    """Train and export the ATCNN."""
    from hlwnet_ros.learning import model_files
    from hlwnet_ros.learning.atcnn_dataset import load_dataset
    from hlwnet_ros.learning.atcnn_torch import TrainConfig
    from hlwnet_ros.learning.train_atcnn import run_training

    cfg = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
                      weight_decay=args.weight_decay, val_fraction=args.val_fraction,
                      patience=args.patience, seed=args.seed, threads=args.threads,
                      shuffle_conditions=not args.no_shuffle)
    out = args.out
    if out is None:
        out = model_files.shipped_model_path('atcnn', load_dataset(args.data, 1).meta.get(
            'scenario_name', 'ji2024'))
    meta = run_training(args.data, out, cfg, log_prefix=args.log, limit=args.limit,
                        progress=not args.quiet, command=command_line())
    if not args.quiet:
        m = meta['metrics']
        print(f'wrote {out}: best epoch {meta["training"]["best_epoch"]}, validation accuracy '
              f'{m["val_accuracy"]:.4f}, loss {m["val_loss"]:.4f}')
    return 0
