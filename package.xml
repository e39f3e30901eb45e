<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>squeal_ros</name>
  <version>0.1.0</version>
  <description>
    Prediction and monitoring of railway curve squeal: a frequency-domain
    limit-cycle model (wheel, rail and contact mobilities, Nyquist stability,
    mono-harmonic power balance, radiation), a tonal squeal detector for
    wayside and onboard microphones, and friction-modifier requests for
    lubrication controllers.
  </description>
  <maintainer email="squeal-ros@example.com">squeal_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages imported by squeal_ros (nodes, squeal-replay, squeal-record) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- Python libraries: rosdep keys of ros/rosdistro rosdep/python.yaml; python3-lz4,
       python3-soundfile and python3-rosbags-pip, which rosdistro lacks, are defined in
       resource/rosdep.yaml (add it as a rosdep source: README, "Building the ROS way") -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-soundfile</exec_depend>
  <!-- salvage of damaged MCAP files decodes lz4 chunks itself -->
  <exec_depend>python3-lz4</exec_depend>
  <!-- rosbags is on PyPI only; pip installs its own dependencies with it,
       among them backports.zstd (Python < 3.14), which salvage imports -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
