"""``hlwnet plot``: the four pictures, from a bag and from a ``simulate --trace`` file."""

import pytest

from hlwnet_ros.bags import plots
from hlwnet_ros.bags.engine_bag import record_engine_run
from hlwnet_ros.engine.run_config import RunConfig
from hlwnet_ros.errors import BagError, ConfigError

PNG = b'\x89PNG\r\n\x1a\n'
CFG = dict(policy='atcnn', interval_s=0.1, ues=5, duration_s=0.5, seed=0, speed_mps=5.0)


@pytest.fixture(scope='module')
def sources(tmp_path_factory):
    """A bag and a trace of the same engine run."""
    from hlwnet_ros.engine.trials import simulate
    root = tmp_path_factory.mktemp('plots')
    cfg = RunConfig(**CFG)
    summary = record_engine_run(cfg, root / 'run')
    simulate(cfg, workers=1, trace_path=str(root / 'trace.npz'))
    return root / 'run', root / 'trace.npz', summary


def test_bag_and_trace_give_the_same_record(sources):
    bag, trace, summary = sources
    a, b = plots.load(bag), plots.load(trace)
    assert a.throughput.shape == b.throughput.shape == (50, 5)
    assert (a.association == b.association).all()
    assert abs(a.positions - b.positions).max() < 1e-12
    assert (a.ap_types == b.ap_types).all() and a.room_m == b.room_m
    moves = a.association_handovers()
    assert len(moves) == summary['handovers']['total'] > 0
    assert sum(m[4] == 'hho' for m in moves) == summary['handovers']['hho']


@pytest.mark.parametrize('which', ['bag', 'trace'])
def test_plot_all_writes_four_pictures(tmp_path, sources, which):
    src = sources[0] if which == 'bag' else sources[1]
    paths = plots.plot_all(src, tmp_path / 'out', frames=4)
    assert [p.name for p in paths] == ['throughput.png', 'association.png', 'room.png',
                                       'run.gif']
    for png in paths[:3]:
        assert png.read_bytes()[:8] == PNG and png.stat().st_size > 5000
    gif = paths[3].read_bytes()
    assert gif[:6] == b'GIF89a' and len(gif) < 1_000_000
    from PIL import Image
    with Image.open(paths[3]) as im:
        assert im.n_frames == 4


def test_cli_plot_and_its_errors(tmp_path, sources, capsys):
    import hlwnet_ros.cli.main as cli_main
    if 'hlwnet_ros.cli.plot' not in cli_main.COMMANDS:
        cli_main.COMMANDS = cli_main.COMMANDS + ('hlwnet_ros.cli.plot',)
    out = tmp_path / 'cli'
    assert cli_main.main(['plot', str(sources[1]), '--out', str(out), '--no-gif']) == 0
    assert sorted(p.name for p in out.iterdir()) == ['association.png', 'room.png',
                                                     'throughput.png']
    assert cli_main.main(['plot', str(sources[0]), '--out', str(out), '--frames', '1']) == 2
    assert '--frames' in capsys.readouterr().err
    assert cli_main.main(['plot', str(sources[1]), '--out', str(out), '--trial', '3']) == 2
    with pytest.raises(BagError):
        plots.load(tmp_path / 'missing')
    with pytest.raises(ConfigError):
        plots.plot_all(sources[1], out, frames=10 ** 6)
