"""Alias of :mod:`hlwnet_ros.learning.train_msnn` for ``hlwnet train msnn``.

``hlwnet_ros/cli/train.py`` looks the MSNN trainer up under this name; the trainer lives in
``train_msnn`` (torch is confined to ``train_*.py`` and ``*_torch.py``). Delete this module
once the CLI names ``train_msnn``.
"""

from hlwnet_ros.learning.train_msnn import add_train_arguments, run_train

__all__ = ['add_train_arguments', 'run_train']
