from setuptools import setup

package_name = "pcaif_ros"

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
    description="ROS 2 plumbing shared by the nodes and the bag tools of the PC-RNN active-inference graph",
    license="GPL-3.0-only",
)
