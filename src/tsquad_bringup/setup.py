"""ament_python package tsquad_bringup: launcher, launch file, fleet description, the tsquad CLI, config/."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = "tsquad_bringup"

# The repository's config/ (one source of truth for nodes and simulator) is installed to
# share/tsquad_bringup/config, where tsquad_msgs_py.params_file.config_dir() finds it when the
# workspace is installed without symlinks. Relative paths: setuptools refuses absolute ones.
_here = os.path.dirname(os.path.abspath(__file__))
_config = os.path.relpath(os.path.join(_here, "..", "..", "config"), _here)
_config_files = []
_KINDS = ("*.yaml", "*.rviz")          # params files and the RViz configuration
_folders = {os.path.dirname(f) for k in _KINDS for f in glob(os.path.join(_config, "**", k), recursive=True)}
for folder in sorted(_folders):
    sub = os.path.relpath(folder, _config)
    dest = os.path.normpath(os.path.join("share", package_name, "config", sub))
    _config_files.append((dest, sorted(f for k in _KINDS for f in glob(os.path.join(folder, k)))))

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", sorted(glob(os.path.join("launch", "*.launch.py")))),
        *_config_files,
    ],
    install_requires=["setuptools"],
    extras_require={"standalone": ["cyclonedds>=11.0.1,<11.1"],   # `tsquad topic` without ROS 2
                    "netns": ["netfilterqueue>=1.1"]},      # the --hosts netns link shaper (docs/network.md)
    zip_safe=True,
    maintainer="tsquad developers",
    maintainer_email="tsquad@example.com",
    description=("Bringup of the tsquad fleet: fleet description, tsquad launch and formation.launch.py, graph "
                 "monitor, recorder, clock and composed nodes, the tsquad command; installs config/."),
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "tsquad = tsquad_bringup.cli:main",
        "clock_node = tsquad_bringup.clock_node:main",
        "composed_node = tsquad_bringup.composed_node:main",
    ]},
)
