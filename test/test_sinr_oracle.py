"""Fidelity: the ji2024 SINR map against the authors' own saved SINR table (MODEL.md §2.3).

The table (``shared/reference/ji2024_sinr_library_16ap_10m.json``, 10000 rows, row =
100 ix + iy, column 0 = WiFi, columns 1..16 = LiFi 1..16, dB) is a validation oracle only;
the product never reads it. Skipped when the file is absent.
"""

import json

import numpy as np
import pytest

from hlwnet_ros.physics import sinr_map
from hlwnet_ros.scenario import PRESETS

ORACLE_NAME = 'ji2024_sinr_library_16ap_10m.json'

#: Acceptance thresholds of the issue.
MAX_MEDIAN_ABS_ERROR_DB = 1.0
MIN_BEST_AP_AGREEMENT = 0.95
MAX_WIFI_MEDIAN_OFFSET_DB = 1.0


@pytest.fixture(scope='module')
def oracle(shared_reference):
    path = shared_reference / ORACLE_NAME
    if not path.is_file():
        pytest.skip(f'{path} is absent')
    with open(path, encoding='utf-8') as fh:
        table = np.asarray(json.load(fh), dtype=float)
    assert table.shape == (10000, 17)
    # row = 100 ix + iy -> (ix, iy); our AP order: LiFi 1..16, then WiFi
    grid = table.reshape(100, 100, 17)
    return np.concatenate([grid[..., 1:], grid[..., :1]], axis=2)


def _clip(values, sc):
    return np.clip(values, sc.sinr_min_db, sc.sinr_max_db)


@pytest.mark.parametrize('cosines', ['wall-normal', 'x-difference'])
def test_ji2024_map_matches_the_authors_table(oracle, cosines):
    sc = PRESETS['ji2024'].replace(nlos_cosines=cosines)
    ours = sinr_map.build(sc).sinr_db
    ref = _clip(oracle, sc)
    assert ours.shape == ref.shape == (100, 100, 17)

    lifi_ours, lifi_ref = ours[..., :16], ref[..., :16]
    above = (lifi_ours > sc.sinr_min_db) | (lifi_ref > sc.sinr_min_db)
    median_abs = np.median(np.abs(lifi_ours - lifi_ref)[above])
    assert median_abs <= MAX_MEDIAN_ABS_ERROR_DB

    same_best = np.mean(lifi_ours.argmax(axis=2) == lifi_ref.argmax(axis=2))
    assert same_best >= MIN_BEST_AP_AGREEMENT

    # WiFi fading is one random draw per cell: compare by distribution
    wifi_offset = np.median(ours[..., 16] - ref[..., 16])
    assert abs(wifi_offset) <= MAX_WIFI_MEDIAN_OFFSET_DB
    assert np.median(ours[..., 16]) == pytest.approx(np.median(ref[..., 16]), abs=1.0)


def test_oracle_has_the_documented_layout(oracle):
    # WiFi peaks at the centre cell (5, 5) side; LiFi 1 is strongest near its AP (1.25, 1.25)
    wifi = oracle[..., 16]
    ix, iy = np.unravel_index(np.argmax(wifi), wifi.shape)
    assert abs(ix - 49.5) <= 3 and abs(iy - 49.5) <= 3
    best = oracle[..., :16].argmax(axis=2)
    assert best[12, 12] == 0 and best[87, 87] == 15
