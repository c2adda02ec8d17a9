from glob import glob

from setuptools import find_packages, setup

package_name = "traj_gen"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["traj_gen", "traj_gen.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/robots", glob("config/robots/*.yaml")),
        ("share/" + package_name + "/config/experiments", glob("config/experiments/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="traj_gen maintainers",
    maintainer_email="traj-gen@example.org",
    description="Contact-implicit trajectory optimization of 3D legged robots for ROS 2.",
    license="Apache-2.0",
    tests_require=["pytest"],
    # The console scripts (planner_node, stitcher_node, traj-gen) are in setup.cfg, where both
    # pip (`make setup`) and the colcon build (CMakeLists.txt, ament_python_install_package with
    # SCRIPTS_DESTINATION) read them: one list for both installs.
)
