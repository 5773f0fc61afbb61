from setuptools import find_packages, setup

package_name = "pcaif_model"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "mujoco"],
    zip_safe=True,
    maintainer="pcaif maintainers",
    maintainer_email="pcaif@example.org",
    description="The model (numpy only) of the PC-RNN active-inference visuomotor architecture",
    license="GPL-3.0-only",
    python_requires=">=3.10",
)
