from setuptools import setup

package_name = "pcaif_ros2cli"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pcaif maintainers",
    maintainer_email="pcaif@example.org",
    description="A stand-in for the ros2 CLI (not in the PyPI ROS 2 wheels): run, topic, node, interface, param, "
                "action, launch, pkg, bag (scripts/ros2)",
    license="GPL-3.0-only",
)
