#!/usr/bin/env python3
"""Point the ROS 2 wheels' exported CMake targets at this interpreter (idempotent).

The ``ros-jazzy-*`` wheels are built on a manylinux image, and the CMake export files
of every interface package (``share/<pkg>/cmake/export_<pkg>__rosidl_generator_pyExport.cmake``)
carry that machine's include directories in ``INTERFACE_INCLUDE_DIRECTORIES``::

    /opt/python/cp311-cp311/include/python3.11
    /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include

CMake refuses targets whose include directories do not exist, so building an interface
package (``rins_msgs``) against them fails at configure time. This script rewrites those
two paths, in every ``<prefix>/share/**/*.cmake``, to ``sysconfig.get_paths()['include']``
and ``numpy.get_include()`` of the interpreter running it. Run it with the venv's python;
running it again changes nothing.

Usage: ``<venv>/bin/python tools/fix_wheel_cmake.py [PREFIX]`` (PREFIX defaults to
``sys.prefix``). Prints one line: how many files were changed.
"""
from __future__ import annotations

import pathlib
import re
import sys
import sysconfig

# The build machine's paths, for any CPython tag the wheels are built for (cp310 ... cp313t).
# The numpy pattern must be applied first: it starts with the same /opt/python/... prefix.
NUMPY_INCLUDE_RE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+t?/lib/python3\.\d+t?/site-packages/numpy/(?:_core|core)/include")
PYTHON_INCLUDE_RE = re.compile(r"/opt/python/cp3\d+-cp3\d+t?/include/python3\.\d+t?")


def fix_file(path: pathlib.Path, python_include: str, numpy_include: str) -> bool:
    """Rewrite one file in place; return True when it changed."""
    text = path.read_text(encoding="utf-8")
    new = NUMPY_INCLUDE_RE.sub(lambda _m: numpy_include, text)
    new = PYTHON_INCLUDE_RE.sub(lambda _m: python_include, new)
    if new == text:
        return False
    tmp = path.with_name(path.name + ".rins-tmp")
    tmp.write_text(new, encoding="utf-8")
    tmp.replace(path)
    return True


def main(argv: list[str]) -> int:
    prefix = pathlib.Path(argv[1] if len(argv) > 1 else sys.prefix)
    share = prefix / "share"
    if not share.is_dir():
        print(f"fix_wheel_cmake: {share} does not exist", file=sys.stderr)
        return 1
    python_include = sysconfig.get_paths()["include"]
    try:
        import numpy
    except ImportError:
        print("fix_wheel_cmake: numpy is not installed in this interpreter", file=sys.stderr)
        return 1
    numpy_include = numpy.get_include()
    for needed in (python_include, numpy_include):
        if not pathlib.Path(needed, "Python.h" if needed == python_include else "numpy").exists():
            print(f"fix_wheel_cmake: warning: {needed} lacks the expected headers", file=sys.stderr)
    changed = sum(fix_file(p, python_include, numpy_include) for p in sorted(share.rglob("*.cmake"))
                  if p.is_file())
    print(f"fix_wheel_cmake: {changed} file(s) changed under {share} "
          f"(python include {python_include}, numpy include {numpy_include})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
