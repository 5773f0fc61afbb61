from glob import glob

from setuptools import setup

package_name = "arm_sim_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pcaif maintainers",
    maintainer_email="pcaif@example.org",
    description="Planar 3-DoF arm simulator node: owns time and episodes, executes joint commands, publishes joint states, pen position, disturbance and pen trace.",
    license="GPL-3.0-only",
    entry_points={"console_scripts": ["arm_sim_node = arm_sim_node.arm_sim_node:main"]},
)
