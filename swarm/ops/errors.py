"""The operator commands' one error, apart from what raises it.

`swarm status` must turn it into one line without importing Zenoh, so it lives
in a module that imports nothing.
"""

from __future__ import annotations


class OpsError(Exception):
    """One line for the user."""
