"""empc_watchdog as an ament_python package (colcon build) and as a plain Python distribution
(pip: its logic without ROS, run by empc's fake robot)."""

from glob import glob

from setuptools import setup

package_name = "empc_watchdog"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="empc maintainers",
    maintainer_email="empc@users.noreply.github.com",
    description="empc's robot-side watchdog: stops the arm when the run's heartbeat falls silent",
    license="MIT",
    python_requires=">=3.8",
    entry_points={"console_scripts": ["empc_watchdog = empc_watchdog.node:main"]},
)
