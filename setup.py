"""Set-up of hlwnet_ros: an ament_python ROS 2 package that is also a plain pip package.

``colcon build`` / ``setup.py install`` puts the executables in ``lib/hlwnet_ros`` (see
setup.cfg) and the data files under ``share/hlwnet_ros``. ``pip install .`` builds a wheel
that also carries the message schemas, launch files and model weights inside the Python
package (``hlwnet_ros/_msg_schemas``, ``hlwnet_ros/_launch``, ``hlwnet_ros/models``), so they
are found at run time without a ROS install (see ``hlwnet_ros/resources.py``).
"""

import os
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

package_name = 'hlwnet_ros'
HERE = os.path.dirname(os.path.abspath(__file__))
SHARE = os.path.join('share', package_name)

#: Files of the sibling ROS interface package ``hlwnet_msgs`` (msg_schemas/).
MSG_SCHEMA_PATTERNS = ('package.xml', 'CMakeLists.txt', 'msg/*.msg', 'srv/*.srv')
LAUNCH_PATTERNS = ('*launch.[pxy][yma]*',)
CONFIG_PATTERNS = ('*.yaml', '*.json')  # parameters, scenarios; the Foxglove layout
MODEL_PATTERNS = ('*.npz', '*.json')

#: Source folder -> (patterns, folder inside the Python package it is also bundled into).
BUNDLED = {
    'msg_schemas': (MSG_SCHEMA_PATTERNS, '_msg_schemas'),
    'launch': (LAUNCH_PATTERNS, '_launch'),
}

#: ROS node executables (``ros2 run hlwnet_ros NAME``), added by the node-graph issue as
#: 'NAME = hlwnet_ros.nodes.NAME:main' for room_sim, access_point, ue_agent,
#: metrics_recorder and lb_controller. Empty until those modules exist.
NODE_EXECUTABLES = [
    'room_sim = hlwnet_ros.nodes.room_sim:main',
    'access_point = hlwnet_ros.nodes.access_point:main',
    'ue_agent = hlwnet_ros.nodes.ue_agent:main',
    'lb_controller = hlwnet_ros.nodes.lb_controller:main',
    'metrics_recorder = hlwnet_ros.nodes.metrics_recorder:main',
    'visualizer = hlwnet_ros.nodes.visualizer:main',
    'hlwnet_compose = hlwnet_ros.graph.compose:main',
]


def _files(folder, patterns):
    """Sorted paths (relative to this file) of the files in ``folder`` matching ``patterns``."""
    found = set()
    for pattern in patterns:
        found.update(glob(os.path.join(folder, pattern), root_dir=HERE))
    return sorted(p for p in found if os.path.isfile(os.path.join(HERE, p)))


def _tree_data_files(folder, patterns, dest):
    """``data_files`` entries installing ``folder``'s matching files under ``dest``."""
    by_dir = {}
    for path in _files(folder, patterns):
        sub = os.path.relpath(os.path.dirname(path), folder)
        by_dir.setdefault(os.path.normpath(os.path.join(dest, sub)), []).append(path)
    return sorted(by_dir.items())


def _data_files():
    """Everything installed under ``share/`` (the ament index marker, package.xml, data)."""
    entries = [
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (SHARE, ['package.xml']),
    ]
    entries += _tree_data_files('launch', LAUNCH_PATTERNS, os.path.join(SHARE, 'launch'))
    entries += _tree_data_files('config', CONFIG_PATTERNS, os.path.join(SHARE, 'config'))
    entries += _tree_data_files(os.path.join(package_name, 'models'), MODEL_PATTERNS,
                                os.path.join(SHARE, 'models'))
    entries += _tree_data_files('msg_schemas', MSG_SCHEMA_PATTERNS,
                                os.path.join(SHARE, 'msg_schemas'))
    return entries


def _read(name):
    """Text of a file next to this one."""
    with open(os.path.join(HERE, name), encoding='utf-8') as fh:
        return fh.read()


class BuildPyWithBundles(build_py):
    """``build_py`` that also copies msg_schemas/ and launch/ into the built package.

    A wheel installs ``data_files`` relative to the environment prefix, where a Python
    program cannot rely on finding them; package data travels with the module. Editable
    installs skip the copy: the source tree is found first at run time.
    """

    def run(self):
        """Build the Python package, then add the bundled folders."""
        super().run()
        if not getattr(self, 'editable_mode', False):
            for src, dst in self._bundle_mapping():
                self.mkpath(os.path.dirname(dst))
                self.copy_file(src, dst, preserve_mode=False)

    def get_outputs(self, include_bytecode=True):
        """Built files, including the bundled copies (so ``--record`` lists them)."""
        outputs = super().get_outputs(include_bytecode)
        if getattr(self, 'editable_mode', False):
            return outputs
        return outputs + [dst for _, dst in self._bundle_mapping()]

    def _bundle_mapping(self):
        pairs = []
        for folder, (patterns, target) in BUNDLED.items():
            for path in _files(folder, patterns):
                rel = os.path.relpath(path, folder)
                dst = os.path.join(self.build_lib, package_name, target, rel)
                pairs.append((os.path.join(HERE, path), dst))
        return pairs


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={package_name: ['models/' + p for p in MODEL_PATTERNS]},
    data_files=_data_files(),
    cmdclass={'build_py': BuildPyWithBundles},
    python_requires='>=3.10',
    install_requires=['setuptools', 'numpy>=2.0', 'numba>=0.60', 'scipy>=1.13',
                      'PyYAML>=6.0', 'tqdm>=4.60', 'threadpoolctl>=3.0'],
    extras_require={
        'graph': ['cyclonedds>=0.10', 'rosbags>=0.10', 'mcap>=1.2', 'mcap-ros2-support>=0.5'],
        'plot': ['matplotlib>=3.8'],
        'train': ['torch>=2.0'],
        'test': ['pytest>=8', 'hypothesis>=6'],
    },
    zip_safe=False,
    maintainer='hlwnet_ros maintainers',
    maintainer_email='hlwnet-ros@example.com',
    description='MS-ATCNN load balancing and adaptive update intervals for hybrid '
                'LiFi/WiFi networks, as a simulation engine and a ROS 2 node graph',
    long_description=_read('README.md'),
    long_description_content_type='text/markdown',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['hlwnet = hlwnet_ros.cli.main:main'] + NODE_EXECUTABLES,
    },
)
