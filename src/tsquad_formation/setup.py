"""ament_python package tsquad_formation (also installable with plain pip)."""
from setuptools import find_packages, setup

package_name = "tsquad_formation"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="tsquad developers",
    maintainer_email="tsquad@example.com",
    description=("Leader-follower artificial-potential-field formation (thesis ch. 5), the offline fleet "
                 "simulator, leader/formation/markers nodes."),
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "leader_node = tsquad_formation.leader_node:main",
        "formation_node = tsquad_formation.formation_node:main",
        "markers_node = tsquad_formation.markers_node:main",
    ]},
)
