from setuptools import setup

package_name = "pcaif_graph"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", ["launch/pcaif.launch.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="pcaif maintainers",
    maintainer_email="pcaif@example.org",
    description="The graph runner of the PC-RNN active-inference ROS 2 graph: pcaif graph run / experiment",
    license="GPL-3.0-only",
    entry_points={
        "pcaif.commands": ["graph = pcaif_graph.cli:register_commands"],
        "console_scripts": ["episode_server = pcaif_graph.episode_server:main"],
    },
)
