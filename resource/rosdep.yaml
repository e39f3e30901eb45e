# rosdep keys that squeal_ros declares in package.xml and that ros/rosdistro's rosdep/python.yaml
# does not define (checked 2026-12-24 against its stored version, commit 000730dc: no python3-lz4,
# python3-soundfile or python3-rosbags-pip; python3-numpy, python3-scipy, python3-yaml,
# python3-matplotlib and python3-pytest are there). Add this file as a rosdep source before
# `rosdep install` (README, "Building the ROS way"):
#   echo "yaml file://$PWD/src/squeal_ros/resource/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-squeal_ros.list
#   rosdep update
# Debian and Ubuntu package lz4 and soundfile (python-lz4, python-soundfile); rosbags is on PyPI only.
# The pip installer installs the versions pip resolves; requirements.txt pins the tested ones.
python3-lz4:
  debian: [python3-lz4]
  ubuntu: [python3-lz4]
  fedora:
    pip:
      packages: [lz4]
python3-soundfile:
  debian: [python3-soundfile]
  ubuntu: [python3-soundfile]
  fedora:
    pip:
      packages: [soundfile]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  fedora:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
