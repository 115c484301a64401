"""The architecture, checked: which package may import which, what is ROS-free, that every
import is declared in package.xml, that functions stay readable, and that ruff is clean.

The allowed import graph (:data:`LAYERS`) is written down once, here; README's Layout
section draws the same picture. Every edge points down, so the graph has no cycle; a new
edge is a design decision: add it here with its reason, or move the code.
"""
from __future__ import annotations

import ast
import pathlib
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

#: Runtime imports each package may make of the other rins packages (its own excluded).
#: Bottom to top: foundations, the shared kinematics, the gimbal, the IMU simulator, the
#: analytic model of the simulated unit, the INS (which knows only its measurements, its
#: configuration and the project's conventions, never the simulator or the schedule),
#: and the tools that compose them.
LAYERS: dict[str, frozenset[str]] = {
    "rins_common": frozenset(),
    "rins_kinematics": frozenset({"rins_common"}),
    "rins_turntable": frozenset({"rins_common", "rins_kinematics", "rins_msgs"}),
    "rins_imu_sim": frozenset({"rins_common", "rins_kinematics", "rins_turntable", "rins_msgs"}),
    "rins_analytic": frozenset({"rins_common", "rins_kinematics", "rins_turntable",
                                "rins_imu_sim"}),
    "rins_ins": frozenset({"rins_common", "rins_msgs"}),
    "rins_tools": frozenset({"rins_common", "rins_kinematics", "rins_turntable", "rins_imu_sim",
                             "rins_analytic", "rins_ins", "rins_msgs"}),
}
PYTHON_PACKAGES = tuple(LAYERS)
RINS = frozenset(LAYERS) | {"rins_msgs"}

#: Modules allowed to import rclpy or ROS message packages; everything else is ROS-free
#: (numpy/scipy only), so it is tested and used without a ROS environment.
ROS_MODULES: dict[str, frozenset[str]] = {
    "rins_common": frozenset({"ros_params", "ros_tf", "testing"}),
    "rins_kinematics": frozenset(),
    "rins_turntable": frozenset({"node"}),
    "rins_imu_sim": frozenset({"node"}),
    "rins_analytic": frozenset(),
    "rins_ins": frozenset({"node"}),
}
ROS_TOP = frozenset({"rclpy", "rcl_interfaces", "rosgraph_msgs", "std_msgs", "sensor_msgs",
                     "geometry_msgs", "nav_msgs", "diagnostic_msgs", "builtin_interfaces",
                     "rins_msgs", "tf2_msgs"})

# Python modules imported by the code -> rosdep key in package.xml.
ROSDEP = {"numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml",
          "matplotlib": "python3-matplotlib"}
# Installed from requirements.lock only (no Jazzy rosdep key); optional or tooling.
PIP_ONLY = {"rosbags", "mcap", "mcap_ros2", "numba", "pytest", "ruamel", "dask", "distributed",
            "pyarrow", "foxglove", "zstandard", "lz4", "websockets", "psutil"}

#: Longest function (lines, ``def`` to its last line) outside a compiled kernel.
MAX_FUNCTION_LINES = 60


def _imports(path: pathlib.Path) -> set[str]:
    """Top-level modules imported anywhere in a file (function-level and TYPE_CHECKING
    imports included: they are edges too), except optional imports guarded by
    ``try: ... except ImportError``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    optional: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Try) and any(
                isinstance(h.type, ast.Name) and h.type.id in ("ImportError", "ModuleNotFoundError")
                for h in node.handlers):
            optional.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    names: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in optional:
            continue
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _modules(pkg: str) -> list[pathlib.Path]:
    return sorted((SRC / pkg / pkg).rglob("*.py"))


def _depends(pkg: str, tags: tuple[str, ...] = ("exec_depend", "depend")) -> set[str]:
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    return {e.text for tag in tags for e in root.findall(tag)}


def test_layers_point_down():
    """The allowed graph itself has no cycle (so 'one way' is a property, not a hope)."""
    order = list(LAYERS)
    for pkg, allowed in LAYERS.items():
        for dep in allowed - {"rins_msgs"}:
            assert order.index(dep) < order.index(pkg), f"{pkg} -> {dep} points up"


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_runtime_imports_follow_the_layers(pkg):
    bad = []
    for path in _modules(pkg):
        for name in sorted((_imports(path) & RINS) - {pkg} - LAYERS[pkg]):
            bad.append(f"{path.relative_to(SRC)} imports {name}")
    assert not bad, (f"edges not in tests/test_architecture.py LAYERS[{pkg!r}] = "
                     f"{sorted(LAYERS[pkg])}:\n" + "\n".join(bad))


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_manifest_follows_the_layers(pkg):
    """package.xml declares no rins package the code may not import."""
    declared = _depends(pkg) & RINS
    assert declared <= LAYERS[pkg], sorted(declared - LAYERS[pkg])


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_tests_import_only_declared_packages(pkg):
    """A package's tests import itself and what its manifest declares (exec or test
    dependencies): never rins_tools from below it."""
    allowed = {pkg} | (_depends(pkg, ("exec_depend", "depend", "test_depend")) & RINS)
    bad = []
    for path in sorted((SRC / pkg / "test").rglob("*.py")):
        for name in sorted((_imports(path) & RINS) - allowed):
            bad.append(f"{path.relative_to(SRC)} imports {name}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("pkg", sorted(ROS_MODULES))
def test_cores_are_ros_free(pkg):
    bad = []
    for path in _modules(pkg):
        if path.stem in ROS_MODULES[pkg]:
            continue
        ros = _imports(path) & ROS_TOP
        if ros:
            bad.append(f"{path.relative_to(SRC)} imports {sorted(ros)}")
    assert not bad, "ROS-free modules importing ROS:\n" + "\n".join(bad)


def _undeclared(pkg: str) -> set[str]:
    declared = _depends(pkg)
    missing = set()
    for path in _modules(pkg):
        for name in _imports(path):
            if name in sys.stdlib_module_names or name == pkg or name in PIP_ONLY:
                continue
            key = ROSDEP.get(name, name)
            if key not in declared:
                missing.add(f"{path.relative_to(SRC)} imports {name} "
                            f"(needs <exec_depend>{key}</exec_depend>)")
    return missing


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_imports_are_declared(pkg):
    assert not _undeclared(pkg), "\n".join(sorted(_undeclared(pkg)))


def _compiled(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """Decorated as a compiled kernel (``@njit`` / ``@njit(...)``)."""
    for d in fn.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name == "njit":
            return True
    return False


def _long_functions(paths: list[pathlib.Path]) -> list[str]:
    """``file:line name: N lines`` for every function over the limit, kernels excepted."""
    out = []
    for path in paths:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _compiled(node):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    out.append(f"{path}:{node.lineno} {node.name}: {n} lines")
    return out


def test_functions_are_short():
    """No function outside a compiled kernel runs past MAX_FUNCTION_LINES (kernels are
    one loop over samples and stay whole for the compiler)."""
    paths = [p.relative_to(ROOT) for pkg in PYTHON_PACKAGES for p in _modules(pkg)]
    long = _long_functions([ROOT / p for p in paths])
    assert not long, f"over {MAX_FUNCTION_LINES} lines:\n" + "\n".join(long)


def test_the_length_check_sees_a_long_function_but_not_a_kernel(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    src = tmp_path / "m.py"
    src.write_text(f"def long():\n{body}\n\n\n@njit(cache=True)\ndef kernel():\n{body}\n\n\n"
                   f"def short():\n    pass\n")
    (found,) = _long_functions([src])
    assert found.endswith(f"long: {MAX_FUNCTION_LINES + 1} lines")


def test_ruff_is_clean():
    """`ruff check` over the repository with its ruff.toml (the pinned ruff of .venv)."""
    ruff = shutil.which("ruff", path=str(pathlib.Path(sys.executable).parent))
    assert ruff, "ruff is pinned in requirements.lock; ./rins installs it into .venv/bin"
    proc = subprocess.run([ruff, "check", "--no-cache", "--output-format", "concise", "."],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
