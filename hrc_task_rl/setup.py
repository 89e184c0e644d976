from glob import glob

from setuptools import find_packages, setup

package_name = "hrc_task_rl"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["assets/*", "policies/*.zip", "policies/*.md", "policies/*.png",
                                 "policies/*.csv"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="hrc developers",
    maintainer_email="hrc@example.org",
    description="PPO task planner, baselines and the Gym adapters over ROS and in-process.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "task_planner = hrc_task_rl.ros.task_planner_node:main",
            "train = hrc_task_rl.train:main",
            "compare = hrc_task_rl.compare:main",
        ],
    },
)
