"""Atomic file output shared by every stage.

A file is written to a temporary name in the target folder and moved into place with
``os.replace``, so a reader (or a crash) never sees a half-written file.
"""

from __future__ import annotations

import os
import struct
import tempfile
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import numpy as np

#: what reading a damaged ``.npz`` can raise (truncated, bit-flipped or not a zip at all):
#: the zip layer (BadZipFile, a CRC mismatch), numpy's header parser (ValueError, EOFError,
#: SyntaxError from its literal header), the zip's own decoders (struct, zlib, Unicode)
UNREADABLE_NPZ: tuple[type[BaseException], ...] = (
    OSError, ValueError, KeyError, EOFError, SyntaxError, TypeError, IndexError,
    zipfile.BadZipFile, struct.error, zlib.error, UnicodeError, NotImplementedError,
    OverflowError, MemoryError,
)


def unreadable_reason(exc: BaseException) -> str:
    """A few words on why a file could not be read (the exception's message, one line)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


def read_text(path: str | os.PathLike, error: type[Exception]) -> str:
    """The UTF-8 text of ``path``; bytes that are not UTF-8 raise ``error`` naming the file."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None


def _umask() -> int:
    """The process umask (read by setting and restoring it: there is no getter)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` when the block succeeds.

    The temporary file is removed if the block raises, so a failed write leaves the previous
    file (if any) untouched. ``suffix`` lets writers that pick their format from the file name
    (meshio) see the right extension.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates 0600; give the file the mode a plain open() would (0666 & ~umask).
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically and return the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_savez(path: str | os.PathLike, arrays: Mapping[str, np.ndarray]) -> Path:
    """Save ``arrays`` as an uncompressed ``.npz`` at ``path`` atomically.

    Uncompressed because particle sets are written at millions of particles per second and
    zlib would dominate the cost (see ``shared/reference/python-stack.md``).
    """
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return Path(path)
