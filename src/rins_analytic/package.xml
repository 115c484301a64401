<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rins_analytic</name>
  <version>0.1.0</version>
  <description>ROS-free analytic error model of the RINS: linear error dynamics, the sensor-error inputs, the covariance tracker and the closed form of the paper (Kim et al. 2018).</description>
  <maintainer email="rins-dev@example.com">rins developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rins_common</exec_depend>
  <exec_depend>rins_kinematics</exec_depend>
  <exec_depend>rins_imu_sim</exec_depend>
  <exec_depend>rins_turntable</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
