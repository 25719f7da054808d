<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>marine_dp</name>
  <version>0.1.0</version>
  <description>
    Dynamic positioning and trajectory tracking of marine vessels: a Fossen-model 3-DOF
    simulator, the adaptive backstepping controller with periodic disturbance estimation of
    Kurtoglu et al. (Ocean Engineering 2020), deterministic lockstep runs and MCAP recording.
  </description>
  <maintainer email="marine-dp@example.com">marine_dp authors</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosidl_adapter</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- No rosdep key, pip only (setup.py): mcap, mcap-ros2-support and rosbags (recording;
       the report decodes with rosbags, and the nodes their inputs, with rclpy where it is
       missing) and daqp (the thrust allocation's QP solver, allocation.solver's default)
       are install_requires; so is numba (the batch engine's compiled steps), declared for
       pip alone here; distributed (marine_dp_evaluate scheduler) is the extra
       'cluster'. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
