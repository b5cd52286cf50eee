"""ament_python package tsquad_dynamics (also installable with plain pip)."""
from setuptools import find_packages, setup

package_name = "tsquad_dynamics"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    # the mujoco plant (mujoco_plant.py) is a pip-only feature: imported only when plant:=mujoco
    extras_require={"mujoco": ["mujoco>=3.2,<4"]},
    zip_safe=True,
    maintainer="tsquad developers",
    maintainer_email="tsquad@example.com",
    description=("Nonlinear quadrotor model, Takagi-Sugeno fuzzy model and RK4 integration (thesis ch. 3), "
                 "batched over vehicles."),
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "dynamics_node = tsquad_dynamics.dynamics_node:main",
        ]
    },
)
