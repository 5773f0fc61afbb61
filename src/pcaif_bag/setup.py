from setuptools import find_packages, setup

package_name = "pcaif_bag"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "matplotlib", "pyyaml", "rosbags"],
    zip_safe=True,
    maintainer="pcaif maintainers",
    maintainer_email="pcaif@example.org",
    description="rosbag2 recorder node and the `pcaif bag` commands (play, info, plot, export, from-dataset)",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "recorder = pcaif_bag.recorder:main",
            "player = pcaif_bag.player:main",
        ],
        "pcaif.commands": ["bag = pcaif_bag.cli:register_commands"],
    },
)
