"""ament_python setup for squeal_ros.

Console scripts are installed to ``lib/squeal_ros`` by colcon (see setup.cfg)
so that ``ros2 run squeal_ros <name>`` finds them, and to ``bin/`` by pip.
"""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'squeal_ros'


def config_data_files():
    """Every file under config/, installed to share/squeal_ros/config/..."""
    entries = {}
    for path in glob('config/**/*', recursive=True):
        if os.path.isfile(path):
            dest = os.path.join('share', PACKAGE, os.path.dirname(path))
            entries.setdefault(dest, []).append(path)
    return sorted(entries.items())


CONSOLE_SCRIPTS = [
    # command-line tools
    'squeal-predict = squeal_ros.cli.predict:main',
    'squeal-detect = squeal_ros.cli.detect:main',
    'squeal-synth = squeal_ros.cli.synth:main',
    'squeal-analyze = squeal_ros.cli.analyze:main',
    'squeal-replay = squeal_ros.cli.replay:main',
    'squeal-record = squeal_ros.cli.record:main',
    'squeal-demo = squeal_ros.cli.demo:main',
    # nodes
    'squeal-predictor = squeal_ros.nodes.predictor_node:main',
    'squeal-detector = squeal_ros.nodes.detector_node:main',
    'squeal-lubricator-sim = squeal_ros.nodes.lubricator_sim_node:main',
    'squeal-curvature = squeal_ros.nodes.curvature_estimator_node:main',
    'squeal-run = squeal_ros.nodes.run_all:main',
    # `ros2 run squeal_ros <name>` names in a ROS workspace
    'predictor = squeal_ros.nodes.predictor_node:main',
    'detector = squeal_ros.nodes.detector_node:main',
    'lubricator_sim = squeal_ros.nodes.lubricator_sim_node:main',
    'curvature_estimator = squeal_ros.nodes.curvature_estimator_node:main',
]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ] + config_data_files(),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='squeal_ros developers',
    maintainer_email='squeal-ros@example.com',
    description='Railway curve squeal prediction and monitoring for ROS 2',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
