"""The .npz model-file format: round trip and clear errors naming the file."""

import json

import numpy as np
import pytest

from hlwnet_ros.errors import ModelFileError
from hlwnet_ros.learning import model_files
from hlwnet_ros.scenario import load_scenario

JI2024 = load_scenario('ji2024')
PAPER = load_scenario('paper')


def _save(path, kind='atcnn', sc=JI2024, **arrays):
    arrays = arrays or {'w': np.arange(6, dtype=np.float32).reshape(2, 3)}
    return model_files.save_model(path, arrays, {'kind': kind, 'scenario_hash': sc.physics_hash(),
                                                 'scenario_name': sc.name, 'note': [1, 2]})


def test_round_trip_keeps_arrays_and_metadata(tmp_path):
    path = _save(tmp_path / 'sub' / 'm.npz')
    arrays, meta = model_files.load_model(path, 'atcnn', JI2024)
    np.testing.assert_array_equal(arrays['w'], np.arange(6, dtype=np.float32).reshape(2, 3))
    assert meta['note'] == [1, 2] and meta['format'] == model_files.FORMAT_VERSION
    assert not (tmp_path / 'sub' / 'm.npz.tmp').exists()


def test_missing_file_names_it(tmp_path):
    with pytest.raises(ModelFileError, match='nothere.npz.*not found'):
        model_files.load_model(tmp_path / 'nothere.npz', 'atcnn')


@pytest.mark.parametrize('content', [b'', b'not a zip file at all', b'PK\x03\x04garbage'])
def test_corrupt_file_names_it(tmp_path, content):
    path = tmp_path / 'broken.npz'
    path.write_bytes(content)
    with pytest.raises(ModelFileError, match='broken.npz'):
        model_files.load_model(path, 'atcnn')


def test_truncated_file_names_it(tmp_path):
    path = _save(tmp_path / 'cut.npz', w=np.random.default_rng(0).random((64, 64)))
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(ModelFileError, match='cut.npz'):
        model_files.load_model(path, 'atcnn')


def test_plain_npz_without_metadata_is_rejected(tmp_path):
    path = tmp_path / 'plain.npz'
    np.savez(path, w=np.zeros(3))
    with pytest.raises(ModelFileError, match='plain.npz.*__meta__'):
        model_files.load_model(path, 'atcnn')


def test_wrong_kind_and_format_are_rejected(tmp_path):
    path = _save(tmp_path / 'm.npz', kind='msnn')
    with pytest.raises(ModelFileError, match="m.npz holds a 'msnn' model, expected 'atcnn'"):
        model_files.load_model(path, 'atcnn')
    odd = tmp_path / 'future.npz'
    meta = json.dumps({'format': 99, 'kind': 'atcnn', 'scenario_hash': 'x'}).encode()
    np.savez(odd, __meta__=np.frombuffer(meta, np.uint8))
    with pytest.raises(ModelFileError, match='future.npz has format 99'):
        model_files.load_model(odd, 'atcnn')


def test_scenario_hash_mismatch_names_file_and_both_hashes(tmp_path):
    path = _save(tmp_path / 'm.npz', sc=JI2024)
    with pytest.raises(ModelFileError) as err:
        model_files.load_model(path, 'atcnn', PAPER)
    text = str(err.value)
    assert 'm.npz' in text and JI2024.physics_hash() in text and PAPER.physics_hash() in text
    model_files.load_model(path, 'atcnn', JI2024.replace(step_s=0.001))  # not a physics field


def test_atcnn_model_load_errors(tmp_path):
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    path = _save(tmp_path / 'partial.npz', cond0_weight=np.zeros((4, 4), np.float32))
    with pytest.raises(ModelFileError, match='partial.npz lacks arrays'):
        AtcnnModel.load(path, JI2024)
    with pytest.raises(ModelFileError, match='atcnn_nopreset.npz'):
        AtcnnModel.load(None, JI2024.replace(name='nopreset'))


def test_shipped_model_loads_for_ji2024_and_refuses_paper():
    from hlwnet_ros.learning.atcnn_inference import AtcnnModel
    path = model_files.shipped_model_path('atcnn', 'ji2024')
    if not path.is_file():
        pytest.skip('no shipped ATCNN model yet')
    model = AtcnnModel.load(None, JI2024)
    assert model.n_slots == 100 and model.n_aps == 17
    assert model.meta['dataset']['samples'] >= 1
    with pytest.raises(ModelFileError, match='atcnn_ji2024.npz'):
        AtcnnModel.load(path, PAPER)
