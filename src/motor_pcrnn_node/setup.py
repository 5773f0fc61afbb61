from glob import glob

from setuptools import setup

package_name = "motor_pcrnn_node"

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
    description="Motor PC-RNN node: motor prediction m, its error against the corrected command m*, hidden causes; online learning.",
    license="GPL-3.0-only",
    entry_points={"console_scripts": ["motor_pcrnn_node = motor_pcrnn_node.motor_pcrnn_node:main"]},
)
