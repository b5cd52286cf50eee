"""ament_python package tsquad_formation (also installable with plain pip)."""
import os
from glob import glob

from setuptools import find_packages, setup

package_name = "tsquad_formation"

# The repository's config/ (one source of truth for nodes and simulator) is installed to
# share/tsquad_formation/config, where tsquad_dynamics.config.config_dir() finds it when the
# workspace is installed without symlinks. Relative paths: setuptools refuses absolute ones.
_here = os.path.dirname(os.path.abspath(__file__))
_config = os.path.relpath(os.path.join(_here, "..", "..", "config"), _here)
_config_files = []
for folder in sorted({os.path.dirname(f) for f in glob(os.path.join(_config, "**", "*.yaml"), recursive=True)}):
    sub = os.path.relpath(folder, _config)
    dest = os.path.normpath(os.path.join("share", package_name, "config", sub))
    _config_files.append((dest, sorted(glob(os.path.join(folder, "*.yaml")))))

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        *_config_files,
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="tsquad developers",
    maintainer_email="tsquad@example.com",
    description="Leader-follower artificial-potential-field formation (thesis ch. 5), the offline fleet simulator and the tsquad command.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": [
        "tsquad = tsquad_formation.cli:main",
        "leader_node = tsquad_formation.leader_node:main",
        "formation_node = tsquad_formation.formation_node:main",
        "markers_node = tsquad_formation.markers_node:main",
        "clock_node = tsquad_formation.clock_node:main",
        "composed_node = tsquad_formation.composed:main",
    ]},
)
