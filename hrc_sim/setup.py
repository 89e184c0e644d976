from glob import glob

from setuptools import find_packages, setup

package_name = "hrc_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["assets/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="hrc developers",
    maintainer_email="hrc@example.org",
    description="PyBullet HRC world and the sim node standing in for a Panda.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = hrc_sim.ros.sim_node:main",
        ],
    },
)
