"""Reading and writing files: atomic writes and one-line input errors.

Every file the project writes goes through :func:`write_atomic` (a temporary file in the same
folder, then ``os.replace``), so an interrupted run never leaves a half-written file behind.
Every problem with a file the user gave is an :class:`InputError` whose message names the file,
the field and the reason on one line.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

__all__ = ["InputError", "check_output_dir", "check_output_file", "check_zip_sizes", "exception_reason",
           "json_number", "read_json", "short_repr", "write_atomic", "write_json"]  # fmt: skip


class InputError(ValueError):
    """Bad user input: ``"<file>: <field>: <reason>"`` on one line."""

    def __init__(self, source: str | os.PathLike[str], field: str, reason: str) -> None:
        self.source, self.field, self.reason = str(source), field, reason
        where = f"{self.source}: {field}" if field else self.source
        super().__init__(f"{where}: {reason}".replace("\n", " "))


def short_repr(value: Any, limit: int = 40) -> str:
    """``repr(value)`` cut to ``limit`` characters: a damaged value quoted in a one-line message."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def json_number(value: Any) -> float:
    """A JSON value as a finite float; ``ValueError`` with a one-line reason if it is not one.

    Rejects true/false (JSON booleans are not numbers), non-numbers, integers beyond float range
    and NaN or infinity (Python's JSON reader accepts them).
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"expected a number, got {short_repr(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise ValueError("number too large") from None
    if not math.isfinite(number):
        raise ValueError(f"not finite ({number})")
    return number


def check_zip_sizes(path: str | os.PathLike[str], field: str = "checkpoint") -> list[str]:
    """The member names of the zip archive ``path``; an :class:`InputError` if it is not a sound one.

    A damaged header can declare a member far larger than the file: reading it would allocate
    that much (the long fuzz profile drove a loader to 23 GB and the OOM killer). So every
    member's stored size must fit in the file, and the unpacked total stay within 64 times the
    file's size (checkpoints barely compress), before anything reads a member.
    """
    path = Path(path)
    size = path.stat().st_size
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
    except Exception as exc:  # a damaged archive can fail in any way while its directory is read
        reason = f"not a readable checkpoint: truncated, or not a zip archive ({exception_reason(exc)})"
        raise InputError(path, field, reason) from None
    for info in infos:
        if info.compress_size > size or info.header_offset > size:
            raise InputError(path, info.filename[:60], "damaged zip entry: it claims more bytes than the file holds")
    if sum(info.file_size for info in infos) > 64 * size + (1 << 20):
        raise InputError(path, field, "damaged zip: its entries claim far more data than the file can unpack to")
    return [info.filename for info in infos]


def _check_parents(path: Path, field: str) -> None:
    """InputError unless the nearest existing ancestor of ``path`` is a folder we can write in."""
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(path, field, f"cannot be created: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(path, field, f"cannot be created: no write permission in {parent}")


def _path_of(path: str | os.PathLike[str], field: str) -> Path:
    """``path`` as a :class:`Path`; an :class:`InputError` if it holds a NUL (the OS would raise ValueError)."""
    if "\0" in str(path):
        raise InputError(repr(str(path)), field, "a path cannot hold a NUL character")
    return Path(path)


def check_output_file(path: str | os.PathLike[str], field: str) -> Path:
    """``path`` as a :class:`Path` if a file can be written there, else an :class:`InputError`.

    For commands to call before any long work, so that a result is never computed only to find
    it cannot be saved. Creates nothing; :func:`write_atomic` creates missing folders.
    """
    path = _path_of(path, field)
    if path.is_dir():
        raise InputError(path, field, "is a folder, expected a file path")
    _check_parents(path, field)
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(path, field, "exists and is not writable")
    return path


def check_output_dir(path: str | os.PathLike[str], field: str) -> Path:
    """``path`` as a :class:`Path` if it is or can become a folder we can write in, else an :class:`InputError`."""
    path = _path_of(path, field)
    if path.exists():
        if not path.is_dir():
            raise InputError(path, field, "is a file, expected a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise InputError(path, field, "no write permission in this folder")
        return path
    _check_parents(path, field)
    return path


def exception_reason(exc: BaseException, limit: int = 160) -> str:
    """``"Type: message"`` of ``exc`` on one line, for the reason of an :class:`InputError`.

    Only the message's first sentence of its first line is kept (library messages such as torch's
    run on with advice), cut to ``limit`` characters.
    """
    lines = str(exc).strip().splitlines()
    text = lines[0] if lines else ""
    head, dot, _ = text.partition(". ")
    text = head + dot.strip() if dot else text
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder, fsync, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; a normal file honours the umask
        with os.fdopen(fd, mode) as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON, atomically."""
    return write_atomic(path, json.dumps(obj, indent=1) + "\n")


def read_json(path: str | os.PathLike[str]) -> Any:
    """Parse a JSON file; a missing file or bad JSON is an :class:`InputError`."""
    path = _path_of(path, "")
    if not path.exists():
        raise InputError(path, "", "no such file")
    if path.is_dir():
        raise InputError(path, "", "is a directory, expected a JSON file")
    try:
        return json.loads(path.read_text())  # NaN/Infinity parse; field validators reject them by name
    except OSError as e:
        raise InputError(path, "", f"cannot be read ({e.strerror or e})") from None
    except RecursionError:
        raise InputError(path, "", "invalid JSON: nested too deeply") from None
    except UnicodeDecodeError as e:
        raise InputError(path, "", f"not UTF-8 text ({e.reason})") from None
    except json.JSONDecodeError as e:
        raise InputError(path, f"line {e.lineno} column {e.colno}", f"invalid JSON: {e.msg}") from None
