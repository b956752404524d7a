"""The ament_python package: install layout for ``ros2 run``, the wheel's bundled data."""

import configparser
import os
import shutil
import stat
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

import hlwnet_ros

PACKAGE = 'hlwnet_ros'
SKIP_DIRS = {'.venv', '.git', 'build', 'dist', 'bags', 'results', '.cache', '.pytest_cache',
             '.hypothesis', '__pycache__'}
# Probe files added to the copied tree so the bundling is tested even for empty folders.
PROBES = {
    'msg_schemas/msg/PackagingProbe.msg': 'int32 value\n',
    'msg_schemas/srv/PackagingProbe.srv': 'int32 a\n---\nint32 b\n',
    'launch/packaging_probe.launch.py': '"""Probe launch file."""\n',
    'hlwnet_ros/models/packaging_probe.npz': '',
}


def _ignore(folder, names):
    return [n for n in names if n in SKIP_DIRS or n.endswith('.egg-info')]


@pytest.fixture(scope='module')
def tree(repo_root, tmp_path_factory):
    """Copy the repository, without venv, caches or build outputs, and add the probes."""
    dest = tmp_path_factory.mktemp('pkg') / 'src'
    shutil.copytree(repo_root, dest, ignore=_ignore, symlinks=True)
    for rel, text in PROBES.items():
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        (dest / rel).write_text(text)
    return dest


def _schema_files(tree):
    """Message-schema files setup.py must install, relative to msg_schemas/."""
    root = tree / 'msg_schemas'
    files = [p for pattern in ('package.xml', 'CMakeLists.txt', 'msg/*.msg', 'srv/*.srv')
             for p in root.glob(pattern)]
    return sorted(str(p.relative_to(root)) for p in files)


def _run(cmd, cwd, env=None):
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f'{cmd} failed:\n{done.stdout}\n{done.stderr}'
    return done


@pytest.fixture(scope='module')
def installed(tree, tmp_path_factory):
    """``setup.py install`` into a fresh prefix, as colcon does for ament_python."""
    prefix = tmp_path_factory.mktemp('prefix')
    _run([sys.executable, 'setup.py', '-q', 'install', '--prefix', str(prefix),
          '--single-version-externally-managed', '--record', str(prefix / 'record.txt')],
         cwd=tree)
    return prefix


@pytest.fixture(scope='module')
def wheel(tree, tmp_path_factory):
    """A wheel built from the tree, as ``pip install .`` builds it."""
    out = tmp_path_factory.mktemp('wheel')
    _run([sys.executable, '-m', 'pip', 'wheel', '.', '--no-deps', '--no-build-isolation',
          '-q', '-w', str(out)], cwd=tree)
    (path,) = out.glob(f'{PACKAGE}-*.whl')
    return path


def _site_packages(prefix):
    return prefix / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / \
        'site-packages'


def test_install_gives_ros2_run_layout(installed, tree):
    exe = installed / 'lib' / PACKAGE / 'hlwnet'
    assert exe.is_file() and exe.stat().st_mode & stat.S_IXUSR
    assert (installed / 'share/ament_index/resource_index/packages' / PACKAGE).is_file()
    share = installed / 'share' / PACKAGE
    assert (share / 'package.xml').is_file()
    assert (share / 'launch/packaging_probe.launch.py').is_file()
    assert (share / 'models/packaging_probe.npz').is_file()
    assert sorted(p.name for p in (share / 'config').glob('*.yaml')) == \
        sorted(p.name for p in (tree / 'config').glob('*.yaml'))
    schemas = _schema_files(tree)
    assert 'msg/PackagingProbe.msg' in schemas
    for rel in schemas:
        assert (share / 'msg_schemas' / rel).is_file(), rel


def test_installed_executable_runs_and_finds_schemas(installed, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(_site_packages(installed)))
    done = _run([str(installed / 'lib' / PACKAGE / 'hlwnet'), '--version'], tmp_path, env)
    assert done.stdout.strip() == f'hlwnet {hlwnet_ros.__version__}'
    code = 'from hlwnet_ros import resources as r; print(r.msg_schema_dir(), r.launch_dir())'
    out = _run([sys.executable, '-c', code], tmp_path, env).stdout.split()
    bundled = _site_packages(installed) / PACKAGE
    assert out == [str(bundled / '_msg_schemas'), str(bundled / '_launch')]


def test_install_record_lists_bundled_files(installed):
    record = (installed / 'record.txt').read_text().splitlines()
    assert any(line.endswith('_msg_schemas/msg/PackagingProbe.msg') for line in record)
    assert any(line.endswith(os.path.join('lib', PACKAGE, 'hlwnet')) for line in record)


def test_wheel_carries_schemas_as_package_data(wheel, tree):
    names = set(zipfile.ZipFile(wheel).namelist())
    data = f'{PACKAGE}-{hlwnet_ros.__version__}.data/data/share/{PACKAGE}'
    for rel in _schema_files(tree):
        assert f'{PACKAGE}/_msg_schemas/{rel}' in names, rel
        assert f'{data}/msg_schemas/{rel}' in names, rel
    assert f'{PACKAGE}/_launch/packaging_probe.launch.py' in names
    assert f'{PACKAGE}/models/packaging_probe.npz' in names
    assert f'{data}/package.xml' in names


def test_unpacked_wheel_finds_its_own_schemas(wheel, tmp_path):
    site = tmp_path / 'site'
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site, [n for n in zf.namelist() if n.startswith(f'{PACKAGE}/')])
    code = 'from hlwnet_ros import resources as r; print(r.msg_schema_dir(), r.models_dir())'
    env = dict(os.environ, PYTHONPATH=str(site))
    out = _run([sys.executable, '-c', code], tmp_path, env).stdout.split()
    assert out == [str(site / PACKAGE / '_msg_schemas'), str(site / PACKAGE / 'models')]


def test_console_scripts_point_at_existing_callables(wheel):
    with zipfile.ZipFile(wheel) as zf:
        text = zf.read(f'{PACKAGE}-{hlwnet_ros.__version__}.dist-info/entry_points.txt')
    parser = configparser.ConfigParser()
    parser.read_string(text.decode())
    scripts = dict(parser['console_scripts'])
    assert scripts['hlwnet'] == 'hlwnet_ros.cli.main:main'
    for name, target in scripts.items():
        ep = metadata.EntryPoint(name, target, 'console_scripts')
        assert callable(ep.load()), name


def test_package_xml_is_format_3_ament_python(repo_root):
    root = ET.parse(repo_root / 'package.xml').getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    assert root.findtext('name') == PACKAGE
    assert root.findtext('version') == hlwnet_ros.__version__
    assert root.findtext('license') == 'Apache-2.0'
    assert root.findtext('export/build_type') == 'ament_python'
    exec_depends = {e.text for e in root.findall('exec_depend')}
    assert {'rclpy', 'rosgraph_msgs', 'builtin_interfaces', 'hlwnet_msgs'} <= exec_depends
    assert {'python3-numpy', 'python3-yaml'} <= exec_depends
    assert {'ament_flake8', 'ament_pep257', 'python3-pytest'} <= \
        {e.text for e in root.findall('test_depend')}


def test_setup_cfg_installs_scripts_for_ros2_run(repo_root):
    cfg = configparser.ConfigParser()
    cfg.read(repo_root / 'setup.cfg')
    assert cfg['develop']['script_dir'] == f'$base/lib/{PACKAGE}'
    assert cfg['install']['install_scripts'] == f'$base/lib/{PACKAGE}'
    assert cfg['flake8']['max-line-length'] == '99'


def test_resource_marker_is_empty(repo_root):
    assert (repo_root / 'resource' / PACKAGE).read_bytes() == b''


def _pins(path):
    pins = {}
    for line in Path(path).read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line and not line.startswith('-r'):
            name, sep, version = line.partition('==')
            assert sep, f'{path}: {line!r} is not pinned with =='
            pins[name] = version
    return pins


def test_requirements_are_pinned_to_the_environment(repo_root):
    for name, version in _pins(repo_root / 'requirements.txt').items():
        try:
            installed = metadata.version(name)
        except metadata.PackageNotFoundError:
            pytest.fail(f'{name} is pinned in requirements.txt but not installed')
        assert installed.split('+')[0] == version, f'{name}: {installed} != {version}'


def test_training_requirements_add_only_torch(repo_root):
    text = (repo_root / 'requirements-train.txt').read_text()
    assert '-r requirements.txt' in text
    assert _pins(repo_root / 'requirements-train.txt') == {'torch': '2.13.0'}


def test_source_tree_schemas_come_first(repo_root):
    from hlwnet_ros import resources

    if not any((repo_root / 'msg_schemas').glob('msg/*.msg')):
        pytest.skip('msg_schemas/ holds no .msg files yet')
    assert resources.msg_schema_dir() == repo_root / 'msg_schemas'


def test_finder_order_source_then_bundled_then_share(tmp_path, monkeypatch):
    from hlwnet_ros import resources
    from hlwnet_ros.errors import HlwnetError

    src, prefix = tmp_path / 'src', tmp_path / 'prefix'
    package = src / PACKAGE
    places = {'source': src / 'msg_schemas', 'bundled': package / '_msg_schemas',
              'share': prefix / 'share' / PACKAGE / 'msg_schemas'}
    for folder in places.values():
        (folder / 'msg').mkdir(parents=True)
        (folder / 'msg' / 'A.msg').write_text('int32 a\n')
    for marker in ('setup.py', 'package.xml'):
        (src / marker).write_text('')
    monkeypatch.setattr(resources, 'PACKAGE_DIR', package)
    monkeypatch.setattr(sys, 'prefix', str(tmp_path / 'no_prefix'))
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    for name in ('source', 'bundled', 'share'):
        assert resources.msg_schema_dir() == places[name]
        shutil.rmtree(places[name])
    with pytest.raises(HlwnetError, match='no message schemas .* found; looked in'):
        resources.msg_schema_dir()
