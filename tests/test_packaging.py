"""Every package of the workspace is a real ROS 2 package: manifest, setup files, resource
marker, console scripts installed where `ros2 run` looks. (That the dependencies match what
the code imports, so a plain `colcon build` + rosdep on a Jazzy install works, is checked
with the layering in test_architecture.py.)"""
from __future__ import annotations

import pathlib
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PYTHON_PACKAGES = ("rins_common", "rins_kinematics", "rins_turntable", "rins_imu_sim", "rins_analytic",
                   "rins_ins", "rins_tools")
CONSOLE_SCRIPTS = {
    "rins_common": {},
    "rins_kinematics": {},
    "rins_analytic": {},
    "rins_turntable": {"turntable_node": "rins_turntable.node:main"},
    "rins_imu_sim": {"imu_sim_node": "rins_imu_sim.node:main"},
    "rins_ins": {"ins_node": "rins_ins.node:main"},
    "rins_tools": {"recorder": "rins_tools.recorder:main", "player": "rins_tools.player:main",
                   "rins": "rins_tools.cli:main", "emulated_ins": "rins_tools.emulated_ins:main",
                   "foxglove_bridge": "rins_tools.foxglove_bridge:main"},
}
EMAIL = re.compile(r"^[A-Za-z0-9._%+-]+@[A-Za-z0-9-]+(\.[A-Za-z0-9-]+)*\.[A-Za-z]{2,}$")


def manifest(pkg: str) -> ET.Element:
    return ET.parse(SRC / pkg / "package.xml").getroot()


def exec_depends(pkg: str) -> set[str]:
    root = manifest(pkg)
    return {e.text for tag in ("exec_depend", "depend") for e in root.findall(tag)}


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES + ("rins_msgs",))
def test_manifest(pkg):
    root = manifest(pkg)
    assert root.get("format") == "3"
    assert root.findtext("name") == pkg
    maintainer = root.find("maintainer")
    assert maintainer is not None and EMAIL.match(maintainer.get("email", "")), \
        "catkin_pkg rejects maintainer emails that do not look real"
    assert root.findtext("license")
    build_type = root.findtext("export/build_type")
    assert build_type == ("ament_cmake" if pkg == "rins_msgs" else "ament_python")


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_ament_python_layout(pkg):
    d = SRC / pkg
    assert (d / "resource" / pkg).is_file(), "ament index marker"
    assert (d / pkg / "__init__.py").is_file()
    assert (d / "test").is_dir() and (d / "config").is_dir()
    cfg = (d / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg}" in cfg and f"install_scripts=$base/lib/{pkg}" in cfg
    setup = (d / "setup.py").read_text()
    assert f"package_name = '{pkg}'" in setup
    declared = dict(re.findall(r"'(\w+) = ([\w.]+:\w+)'", setup))
    assert declared == CONSOLE_SCRIPTS[pkg]


def test_rins_common_ships_the_scenarios():
    assert "package_data={package_name: ['scenarios/*.yaml']}" in (
        SRC / "rins_common" / "setup.py").read_text()


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_built_and_indexed(pkg):
    install = ROOT / "install"
    if not (install / "setup.bash").is_file():
        pytest.skip("workspace not built (run through ./rins test)")
    assert (install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()
    assert (install / pkg / "share" / pkg / "package.xml").exists()
    for script in CONSOLE_SCRIPTS[pkg]:
        assert (install / pkg / "lib" / pkg / script).is_file(), f"`ros2 run {pkg} {script}`"


def test_rins_common_ros_dependencies_only_for_its_ros_modules():
    """rins_common's ROS-aware modules are ros_params (the nodes' parameter helper), ros_tf
    (the /tf builder) and testing; its manifest declares exactly what they need beyond
    numpy/scipy/yaml."""
    assert exec_depends("rins_common") == {"python3-numpy", "python3-scipy", "python3-yaml",
                                           "rclpy", "rcl_interfaces", "rosgraph_msgs",
                                           "geometry_msgs", "tf2_msgs"}


def test_rins_common_core_imports_without_ros():
    """The ROS-free modules of rins_common never pull rclpy in."""
    modules = sorted(p.stem for p in (SRC / "rins_common" / "rins_common").glob("*.py")
                     if p.stem not in ("__init__", "ros_params", "ros_tf", "testing"))
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module('rins_common.' + m)\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces', 'rosgraph_msgs'))\n"
            "sys.exit('imported ' + ', '.join(bad) if bad else 0)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def _block_comment_above(lines: list[str], i: int) -> bool:
    """True when the block of field lines containing line i starts below a comment."""
    while i > 0:
        i -= 1
        above = lines[i].strip()
        if not above:
            return False
        if above.startswith("#"):
            return True
    return False


def test_every_interface_is_generated_and_documented():
    cmake = (SRC / "rins_msgs" / "CMakeLists.txt").read_text()
    msgs = sorted((SRC / "rins_msgs" / "msg").glob("*.msg"))
    assert msgs
    for msg in msgs:
        assert f'"msg/{msg.name}"' in cmake, f"{msg.name} missing from rosidl_generate_interfaces"
        lines = msg.read_text().splitlines()
        for i, line in enumerate(lines):
            code = line.split("#", 1)[0].strip()
            if not code:
                continue
            commented = "#" in line or _block_comment_above(lines, i)
            assert commented, f"{msg.name}:{i + 1}: field without a comment (units, frame): {line!r}"
