from glob import glob

from setuptools import setup

package_name = "visual_pcrnn_node"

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
    description="Visual PC-RNN node: visual prediction, error and hidden causes of the letter being written; predict / infer / learn.",
    license="GPL-3.0-only",
    entry_points={"console_scripts": ["visual_pcrnn_node = visual_pcrnn_node.visual_pcrnn_node:main"]},
)
