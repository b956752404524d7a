"""``hlwnet bag info``: topics, types, counts and duration; counts equal summary.json's."""

import json
import shutil

import pytest

from hlwnet_ros.bags.engine_bag import record_engine_run
from hlwnet_ros.bags.info import bag_info, format_info
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import BagError


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    """(folder, summary) of a 4-UE, 0.3 s engine run recorded into a bag."""
    folder = tmp_path_factory.mktemp('info') / 'run1'
    cfg = RunConfig(policy='atcnn-lr', ues=4, duration_s=0.3, seed=2, speed_mps=3.0)
    return folder, record_engine_run(cfg, folder)


@pytest.fixture
def cli():
    """``hlwnet`` main with the bag command registered."""
    import hlwnet_ros.cli.main as cli_main
    if 'hlwnet_ros.cli.bag' not in cli_main.COMMANDS:
        cli_main.COMMANDS = cli_main.COMMANDS + ('hlwnet_ros.cli.bag',)
    return cli_main.main


def test_info_counts_equal_the_summary(bag):
    folder, summary = bag
    info = bag_info(folder)
    counts = {t['name']: t['count'] for t in info['topics']}
    assert counts == summary['messages_by_topic']
    assert info['messages'] == summary['messages'] == sum(counts.values())
    assert info['summary_count_differences'] == []
    assert counts['/hlwnet/throughput'] == 30 and counts['/ue_3/channel_state'] == 30
    assert info['duration_ns'] == 290_000_000
    types = {t['name']: t['type'] for t in info['topics']}
    assert types['/clock'] == 'rosgraph_msgs/msg/Clock'
    assert types['/ap_0/admit_handover/_service_event'] == 'hlwnet_msgs/srv/AdmitHandover_Event'
    assert info['compression'] == ['zstd'] and info['profile'] == 'ros2'


def test_text_looks_like_ros2_bag_info(bag):
    text = format_info(bag_info(bag[0]))
    assert 'Files:             run1_0.mcap' in text
    assert 'Duration:          0.290000000s' in text
    assert 'Messages:          ' in text
    assert '| Type: hlwnet_msgs/msg/StepThroughput' in text and 'Count: 30 ' in text
    assert 'message counts match' in text


def test_cli_info_and_a_count_mismatch(tmp_path, bag, cli, capsys):
    folder = tmp_path / 'copy'
    shutil.copytree(bag[0], folder)
    assert cli(['bag', 'info', str(folder)]) == 0
    assert '/hlwnet/step_done' in capsys.readouterr().out
    assert cli(['bag', 'info', str(folder / 'run1_0.mcap'), '--json']) == 0
    assert json.loads(capsys.readouterr().out)['messages'] == bag[1]['messages']
    doc = json.loads((folder / 'summary.json').read_text())
    doc['messages_by_topic']['/hlwnet/throughput'] += 2
    (folder / 'summary.json').write_text(json.dumps(doc))
    assert cli(['bag', 'info', str(folder)]) == 1
    out = capsys.readouterr().out
    assert 'counts DIFFER' in out and '/hlwnet/throughput: bag 30, summary 32' in out


def test_missing_and_unfinished_bags(tmp_path, bag, cli, capsys):
    assert cli(['bag', 'info', str(tmp_path / 'nope')]) == 2
    assert 'no bag' in capsys.readouterr().err
    folder = tmp_path / 'cut'
    shutil.copytree(bag[0], folder)
    mcap = folder / 'cut_0.mcap'
    (folder / 'run1_0.mcap').rename(mcap)
    mcap.write_bytes(mcap.read_bytes()[:-500])
    with pytest.raises(BagError, match='bag recover'):
        bag_info(folder)
    assert cli(['bag']) == 2
