<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>repatt_ros</name>
  <version>0.1.0</version>
  <description>Rep-Att swarm foraging: one controller core (random walk whose turn probability
    follows the temporal gradient of repulsion and attraction sound signals), a fast headless
    engine, ROS 2 controller nodes and a pybullet Turtlebot2 world.</description>
  <maintainer email="repatt@example.org">repatt_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every third-party import of repatt_ros/ and sim_world/ has its rosdep key here or is one
       of the keyless pip packages that README.md ("Installing on a robot") lists;
       test/core/test_package_xml.py checks both against the code. -->

  <!-- ROS 2 -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- kobuki_bridge: the Kobuki driver's BumperEvent -->
  <exec_depend>kobuki_ros_interfaces</exec_depend>

  <!-- Python -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <!-- world_node (pybullet world), installed by rosdep through pip -->
  <exec_depend>python3-pybullet-pip</exec_depend>
  <!-- mic_driver_node: sounddevice (through pip) and the PortAudio library it loads -->
  <exec_depend>python3-sounddevice-pip</exec_depend>
  <exec_depend>portaudio19-dev</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-catkin-pkg-modules</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
