<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pcaif_model</name>
  <version>0.1.0</version>
  <description>The model of the PC-RNN active-inference visuomotor architecture, numpy only: PC-RNN and its local rules, the arm, the controller, precision, forward models, sensing, the step protocol, recognition, configs, data and model files.</description>
  <maintainer email="pcaif@example.org">pcaif maintainers</maintainer>
  <license>GPL-3.0-only</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
