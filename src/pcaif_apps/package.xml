<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pcaif_apps</name>
  <version>0.1.0</version>
  <description>The applications of the PC-RNN active-inference visuomotor architecture: the pcaif command, offline training loops, data fetching, plots, the paper's experiments and the baselines.</description>
  <maintainer email="pcaif@example.org">pcaif maintainers</maintainer>
  <license>GPL-3.0-only</license>

  <exec_depend>pcaif_model</exec_depend>
  <exec_depend>pcaif_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- dtaidistance (DTW, the recognition experiment's 1-NN reference) has no rosdep key: it comes
       from PyPI with requirements.txt -->
  <!-- dask and distributed: optional (`pcaif experiment NAME --dask ADDRESS`, a lazy import); from
       PyPI with requirements.txt -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
