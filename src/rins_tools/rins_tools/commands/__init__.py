"""Subcommands of ``./rins``: module ``<name>`` defines ``cmd_<name>(args) -> int``.

``rins_tools.cli`` imports a module only when its subcommand is called, so a command's
heavy imports (numba, rclpy, matplotlib) cost nothing to the others.
"""
