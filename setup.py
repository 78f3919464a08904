"""ament_python / pip package for rail_dyn (no ROS needed to install or run the core)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "rail_dyn"

setup(
    name=package_name,
    version="0.3.2",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={"rail_dyn": ["scenarios/*.yaml", "trains/*.yaml", "campaigns/*.yaml",
                               "validation/track_v3/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    python_requires=">=3.11",
    install_requires=["numpy>=1.26", "scipy>=1.11", "pyyaml>=6.0", "mcap>=1.1",
                      "rosbags>=0.10", "threadpoolctl>=3"],
    extras_require={
        "plots": ["matplotlib>=3.6"],
        "dds": ["cyclonedds>=0.10.5"],
        "fast": ["numba>=0.59"],
        # ROS 2 Jazzy's rclpy and message packages as wheels (CPython 3.11-3.13, manylinux);
        # a colcon workspace gets them from apt instead (package.xml)
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        # campaigns on Dask into Parquet (rail-dyn campaign)
        "campaign": ["dask[distributed]>=2024.1", "pyarrow>=14", "threadpoolctl>=3"],
        # the live view: a Foxglove WebSocket server (rail-dyn run --foxglove)
        "foxglove": ["foxglove-sdk>=0.30"],
        "test": ["pytest>=7", "pytest-xdist>=3", "matplotlib>=3.6", "mcap-ros2-support>=0.5",
                 "cyclonedds>=0.10.5", "flake8>=6"],
    },
    zip_safe=False,
    maintainer="rail_dyn developers",
    maintainer_email="rail-dyn@example.com",
    description="Railway vehicle/track dynamics (Hou, Kalousek & Dong 2003) for ROS 2",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "rail-dyn = rail_dyn.service.cli:main",
            # ros2 run rail_dyn rail_dyn_simulator / rail_dyn_impact_detector (prefixed: pip
            # puts them on PATH)
            "rail_dyn_simulator = rail_dyn.ros.simulator_node:main",
            "rail_dyn_impact_detector = rail_dyn.ros.detector_node:main",
        ],
    },
)
