"""The wheel carries every sub-package: pyproject's explicit package list (needed for the
package-dir mapping engine/ -> shipid.engine) must name each folder that holds an __init__.py, or
an installed shipid would miss it (the editable install used by the tests would not notice)."""
from __future__ import annotations

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_folder_is_in_the_wheel():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = set()
    for name, folder in cfg["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base)
            if ".venv" in rel.parts or "__pycache__" in rel.parts:
                continue
            found.add(".".join((name, *rel.parts)) if rel.parts else name)
    assert found <= listed, f"not in pyproject [tool.setuptools] packages: {sorted(found - listed)}"
