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


def _temp_copy(path: Path, data) -> str:
    """`data` (str: UTF-8 text, or bytes) written and synced to a temporary file beside `path`."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent if str(path.parent) else ".")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)                   # mkstemp makes it private; a written file is not
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return tmp


def write_files(items, overwrite: bool = False, flag: str = "overwrite=True") -> list[Path]:
    """Write several files all or none: every target is checked first (`check_output`), every
    content goes to a temporary file beside its target, and only when all are written are they
    renamed over the targets.  items: [(path, str | bytes), ...]."""
    targets = [check_output(p, overwrite, flag) for p, _ in items]
    if len({t.resolve() for t in targets}) != len(targets):
        raise InputError("the same output file is given twice: " + ", ".join(map(str, targets)))
    done = []
    try:
        for target, (_, data) in zip(targets, items):
            done.append((_temp_copy(target, data), target))
    except (OSError, MemoryError) as e:
        for tmp, _ in done:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        bad = targets[len(done)]
        why = getattr(e, "strerror", None) or e.__class__.__name__
        raise InputError(f"{bad}: cannot write: {why}; nothing was written") from None
    for tmp, target in done:
        os.replace(tmp, target)
    return targets


def write_text(path, text, overwrite: bool = False, flag: str = "overwrite=True") -> Path:
    """Write `text` (UTF-8; or bytes) to `path` atomically; refuses an existing file unless `overwrite`."""
    return write_files([(path, text)], overwrite, flag)[0]
