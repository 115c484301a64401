#!/usr/bin/env python3
"""Write requirements.lock from a working virtual environment.

Run it with the interpreter of the venv to freeze, e.g.::

    /tmp/probe/bin/python tools/freeze_lock.py > requirements.lock

It is ``pip freeze --all`` with two corrections:

* the ROS 2 wheels (``ros-<pkg>``) ship the egg-info of the original colcon build
  (``rclpy-7.1.5-py3.11.egg-info``, ``std_msgs-5.3.6...``). Those show up in
  ``pip freeze`` as distributions that do not exist on any index, so a lock that
  contains them cannot be installed. They are recognised by having no ``INSTALLER``
  record and are left out;
* ``pip`` itself is left out (the venv brings its own); ``setuptools`` is kept,
  since colcon builds the ament_python packages with it and Python >= 3.12 venvs
  do not include it.
"""
from __future__ import annotations

import importlib.metadata as md
import sys

HEADER = """\
# Exact pins for the rins virtual environment (.venv), installed by ./rins.
# Regenerate: see README 'Dependencies' (tools/freeze_lock.py).
"""

SKIP = {"pip"}


def main() -> int:
    pins: dict[str, str] = {}
    for dist in md.distributions():
        name = dist.metadata["Name"]
        if not name or name.lower() in SKIP:
            continue
        if not dist.read_text("INSTALLER"):
            continue  # egg-info bundled inside another wheel, not installable
        pins[name] = dist.version
    sys.stdout.write(HEADER)
    for name in sorted(pins, key=str.lower):
        sys.stdout.write(f"{name}=={pins[name]}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
