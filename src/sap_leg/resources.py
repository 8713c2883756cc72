"""Where the package's files are.

``config/`` and the interface package's ``.msg`` files are package data (``src/sap_leg/data/config`` and
``data/msg`` link to the checkout's ``config/`` and ``msg_schemas/msg``; a wheel holds copies), found
through importlib.resources, so ``pip install .`` works from any directory. The tools that start graph
processes (launch_graph.sh, start_node.sh) need a checkout: :func:`checkout_root` says so when there is none.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

__all__ = ["checkout_root", "config_dir", "msg_dir"]


def _data(name: str) -> Path:
    return Path(str(files("sap_leg") / "data" / name))


def config_dir() -> Path:
    """The ``config/`` directory (``SAPLEG_CONFIG_DIR`` overrides it)."""
    env = os.environ.get("SAPLEG_CONFIG_DIR")
    return Path(env) if env else _data("config")


def msg_dir() -> Path:
    """The ``.msg`` files of sap_leg_interfaces (msg_schemas/msg)."""
    return _data("msg")


def checkout_root() -> Path:
    """The repository checkout this package runs from (its ``scripts/`` start the graph's processes).

    Raises:
        FileNotFoundError: an installed package without the checkout.
    """
    root = Path(__file__).resolve().parents[2]
    if not (root / "scripts" / "launch_graph.sh").is_file():
        raise FileNotFoundError(
            f"no checkout of the project around {Path(__file__).parent}: this tool starts "
            "scripts/launch_graph.sh or scripts/start_node.sh; run it from a clone (README)"
        )
    return root
