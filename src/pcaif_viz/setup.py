from setuptools import setup

package_name = "pcaif_viz"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "foxglove-sdk"],
    zip_safe=True,
    maintainer="pcaif maintainers",
    maintainer_email="pcaif@example.org",
    description="Live view of the pcaif graph: every topic served over the Foxglove WebSocket protocol (bridge, pcaif viz)",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": ["bridge = pcaif_viz.bridge:main"],
        "pcaif.commands": ["viz = pcaif_viz.cli:register_commands"],
    },
)
