"""ament_python package tsquad_msgs_py (also installable with plain pip)."""
from setuptools import find_packages, setup

package_name = "tsquad_msgs_py"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    # the loopback-only Cyclone DDS configuration must be found after a non-editable install
    package_data={package_name: ["cyclonedds_loopback.xml"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "PyYAML"],
    extras_require={"standalone": ["cyclonedds>=11.0.1,<11.1"]},
    zip_safe=False,
    maintainer="tsquad developers",
    maintainer_email="tsquad@example.com",
    description="tsquad messages, numpy conversions and an rclpy-shaped runtime that runs on rclpy "
    "or on Cyclone DDS from PyPI speaking the ROS 2 wire.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": []},
)
