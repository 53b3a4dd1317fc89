"""The scalejam explorer: a viser web app over ``scalejam_core``.

``scalejam serve`` or ``python -m scalejam_app`` starts it. Importing this package does not import
viser; ``app.server`` does. Its packages are the ``explorer`` extra (``pip install
'scalejam[explorer]'``): :func:`require_explorer` says so when they are missing.
"""

from __future__ import annotations

import importlib.util

__all__ = ["EXPLORER_PACKAGES", "require_explorer"]

# What the explorer imports beyond the core (the `explorer` extra in pyproject.toml;
# tests/test_packaging.py checks the two agree).
EXPLORER_PACKAGES = ("viser", "zstandard", "websockets", "msgspec")


def require_explorer(command: str) -> None:
    """Raise ``CliError`` naming what is missing when the explorer's packages are not here."""
    from scalejam_core.cli import CliError  # noqa: PLC0415

    missing = [name for name in EXPLORER_PACKAGES if importlib.util.find_spec(name) is None]
    if missing:
        raise CliError(f"{command} needs the explorer, and {', '.join(missing)} "
                       f"{'is' if len(missing) == 1 else 'are'} not installed: pip install "
                       "'scalejam[explorer]' (from a clone: pip install -e '.[explorer]')")
