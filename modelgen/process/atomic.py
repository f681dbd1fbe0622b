"""Atomic file writes: a file is either the old one or the new complete one, never half written."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import IO, Iterator


@contextlib.contextmanager
def atomic_file(target: str | Path, mode: str = "wb", **kwargs) -> Iterator[IO]:
    """A temporary file beside ``target``, moved over it with ``os.replace`` when the block ends without error.

    On an error (or an interruption) inside the block the temporary file is removed and ``target`` is left
    as it was. The new file gets ordinary permissions (mkstemp would leave it 0600).
    """
    target = Path(target)
    import tempfile  # here, not at import: it imports random, which a run that writes no file does not need

    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
    try:
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write(target: str | Path, content: bytes) -> None:
    """Write ``content`` to ``target`` atomically."""
    with atomic_file(target) as handle:
        handle.write(content)
