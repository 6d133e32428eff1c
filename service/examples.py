"""The bundled scenario files, read once for /docs examples and the viewer's example list.

Robust by design: a missing folder gives none, an unreadable or non-object file is skipped with a
warning, so documentation can never stop the service from starting.
"""

from __future__ import annotations

import json
import logging
import sysconfig
from pathlib import Path
from typing import Any

__all__ = ["BUNDLED_EXAMPLES", "INSTALLED_EXAMPLES", "REPOSITORY_EXAMPLES", "read_examples"]

logger = logging.getLogger(__name__)

REPOSITORY_EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
"""The repository's scenario files (a source checkout or an editable install)."""

INSTALLED_EXAMPLES = Path(sysconfig.get_path("data")) / "share" / "detour" / "examples"
"""Where a wheel installs the same files (``[tool.setuptools.data-files]``; in the image,
``/opt/detour/share/detour/examples``)."""

BUNDLED_EXAMPLES = REPOSITORY_EXAMPLES if REPOSITORY_EXAMPLES.is_dir() else INSTALLED_EXAMPLES
"""The scenario files this installation bundles: the repository's, else the installed copy."""


def read_examples(folder: Path | None = None) -> dict[str, dict[str, Any]]:
    """The JSON objects of ``folder/*.json`` (default: the bundled ones) by file stem."""
    folder = folder or BUNDLED_EXAMPLES
    if not folder.is_dir():
        return {}
    found: dict[str, dict[str, Any]] = {}
    for path in sorted(folder.glob("*.json")):
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            logger.warning("skipping example %s: %s", path.name, exc)
            continue
        if isinstance(document, dict):
            found[path.stem] = document
        else:
            logger.warning("skipping example %s: not a JSON object", path.name)
    return found
