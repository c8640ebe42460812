"""Writing files: checks before any work (`check_output`) and atomic writes (`write_text`): the text
goes to a temporary file in the target folder that is renamed over the target, so a crash or a
full disk never leaves a truncated file behind, and nothing existing is replaced unless asked."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import InputError


def check_output(path, overwrite: bool = False, flag: str = "--force") -> Path:
    """InputError unless `path` can be written: not an existing file (unless `overwrite`), not a
    directory or special file, in an existing writable folder."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory; give a file name")
    if path.exists() or path.is_symlink():
        if not path.is_file():
            raise InputError(f"{path}: exists and is not a regular file; refusing to write to it")
        if not overwrite:
            raise InputError(f"{path}: file exists (use {flag} to replace it)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{path}: folder {parent} does not exist" if not parent.exists()
                         else f"{path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK):
        raise InputError(f"{path}: folder {parent} is not writable")
    return path


def write_text(path, text: str, overwrite: bool = False, flag: str = "overwrite=True") -> Path:
    """Write `text` (UTF-8) to `path` atomically; refuses an existing file unless `overwrite`."""
    path = check_output(path, overwrite, flag)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent if str(path.parent) else ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)                   # mkstemp makes it private; a written file is not
        os.replace(tmp, path)
    except OSError as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise InputError(f"{path}: cannot write: {e.strerror or e}") from None
    return path
