"""Errors that are the user's to fix (bad key, bad value, bad file): exit status 2."""
from __future__ import annotations


class UserError(Exception):
    """A mistake in user input. The message names the key or file, the value, and
    what is allowed; the command line prints it without a traceback and exits 2."""
