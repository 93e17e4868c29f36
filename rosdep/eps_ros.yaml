# rosdep keys eps_ros needs that ros/rosdistro's rosdep/*.yaml do not define (checked
# 2026-12), shipped with the package until they are added upstream. Register this file
# once (README, "On a machine with ROS 2"):
#   echo "yaml file://$PWD/src/eps_ros/rosdep/eps_ros.yaml" | \
#     sudo tee /etc/ros/rosdep/sources.list.d/50-eps-ros.list && rosdep update
python3-threadpoolctl:
  alpine: [py3-threadpoolctl]
  arch: [python-threadpoolctl]
  debian: [python3-threadpoolctl]
  fedora: [python3-threadpoolctl]
  osx:
    pip:
      packages: [threadpoolctl]
  ubuntu: [python3-threadpoolctl]
python3-rerun-sdk-pip:
  debian:
    pip:
      packages: [rerun-sdk]
  fedora:
    pip:
      packages: [rerun-sdk]
  osx:
    pip:
      packages: [rerun-sdk]
  ubuntu:
    pip:
      packages: [rerun-sdk]
python3-rosbags-pip:
  debian:
    pip:
      packages: [rosbags]
  fedora:
    pip:
      packages: [rosbags]
  osx:
    pip:
      packages: [rosbags]
  ubuntu:
    pip:
      packages: [rosbags]
