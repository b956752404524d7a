"""Learning: datasets, torch training, the ``.npz`` model format and numpy inference.

Only ``*_torch.py`` and ``train_*.py`` modules import torch; inference (ATCNN, MSNN) is numpy.
"""
