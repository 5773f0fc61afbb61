from glob import glob

from setuptools import setup

package_name = "aif_controller_node"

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
    description="Active-inference controller node: forward model, sensory error, intermittent control, m* for the motor node and the motor-to-visual target.",
    license="GPL-3.0-only",
    entry_points={"console_scripts": ["aif_controller_node = aif_controller_node.aif_controller_node:main"]},
)
