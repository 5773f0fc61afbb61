from setuptools import find_packages, setup

package_name = "pcaif_apps"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "matplotlib", "tqdm", "pyyaml"],
    # optional: `pcaif experiment NAME --dask ADDRESS` (imported lazily by pcaif_apps.experiments.sweep)
    extras_require={"dask": ["dask", "distributed"]},
    zip_safe=True,
    maintainer="pcaif maintainers",
    maintainer_email="pcaif@example.org",
    description="The pcaif command, training, experiments and baselines of the PC-RNN active-inference visuomotor architecture",
    license="GPL-3.0-only",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": ["pcaif = pcaif_apps.cli:main"],
        "pcaif.commands": ["data = pcaif_apps.fetch:register_commands",
                           "write-body = pcaif_apps.body_writing:register_commands",
                           "babble-body = pcaif_apps.body_babbling:register_commands"],
    },
)
