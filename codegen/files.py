"""Output written whole or not at all: temporary folders beside the output that the next run can
tell from a live run's, an atomic replace of a folder, and the clean-up after killed runs.

Used by ``slipest codegen`` and the report commands (:mod:`slipest.report`); it sits in codegen/ so that the
generator imports nothing of the command line (slipest/), which imports the generator.
"""

from __future__ import annotations

import ctypes
import errno
import functools
import os
import re
import secrets
import shutil
import sys
from pathlib import Path

#: Prefix of the temporary folders the commands write beside (or, for codegen, inside) their output:
#: ``.slipest-tmp-PID-HEX`` (the new output being written) and ``.slipest-old-PID-HEX`` (an old report
#: moved aside, only where the folders cannot be exchanged in one step). PID is the writing process,
#: so the next run can tell a killed run's folders from a live one's.
TMP_PREFIX = ".slipest-"
_RENAME_EXCHANGE = 2   # linux/fs.h
_AT_FDCWD = -100


def new_temp_dir(parent: Path, kind: str = "tmp") -> Path:
    """A new empty folder ``parent/.slipest-KIND-PID-HEX``, mode 0777 less the umask (as ``mkdir``;
    ``tempfile.mkdtemp`` would give 0700, and the folder becomes the output)."""
    while True:
        path = parent / f"{TMP_PREFIX}{kind}-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            path.mkdir(0o777)
            return path
        except FileExistsError:
            continue


def _writer_alive(name: str) -> bool:
    m = re.fullmatch(re.escape(TMP_PREFIX) + r"(?:tmp|old)-(\d+)-[0-9a-f]+", name)
    if not m:
        return True          # not one of ours: leave it
    pid = int(m.group(1))
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover_killed_runs(parent: Path):
    """Clean up after runs killed while writing into ``parent``: an old report moved aside by a run
    killed between its two renames (the fallback of :func:`replace_dir`) is put back where it was if
    nothing took its place; every other temporary folder of a dead writer is removed."""
    try:
        entries = [p for p in parent.iterdir() if p.name.startswith(TMP_PREFIX) and p.is_dir()]
    except OSError:
        return
    for d in entries:
        if _writer_alive(d.name):
            continue
        if d.name.startswith(TMP_PREFIX + "old-"):
            for kept in d.iterdir():   # one entry: the report, under its own name
                if not (parent / kept.name).exists():
                    os.rename(kept, parent / kept.name)
        shutil.rmtree(d, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    renameat2 = getattr(_libc(), "renameat2", None) if sys.platform.startswith("linux") else None
    if renameat2 is None:
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False         # a filesystem (or kernel) without the exchange: the fallback
    raise OSError(err, os.strerror(err), str(b))


@functools.cache
def _libc():
    return ctypes.CDLL(None, use_errno=True)


def replace_dir(new: Path, out: Path):
    """Put the complete folder ``new`` at ``out``, replacing an existing ``out`` atomically.

    Linux: the two folders are exchanged in one rename (RENAME_EXCHANGE), then the old one is removed,
    so ``out`` is the old or the new folder at every moment. Elsewhere (or on a filesystem without the
    exchange) the old folder is first renamed into ``.slipest-old-PID-HEX/`` beside it; a kill before
    the second rename leaves ``out`` absent for an instant, and the next run puts the old folder back
    (:func:`recover_killed_runs`)."""
    if not out.exists():
        os.rename(new, out)
        return
    if _exchange(new, out):
        shutil.rmtree(new, ignore_errors=True)     # now the old folder
        return
    aside = new_temp_dir(out.parent, "old")
    os.rename(out, aside / out.name)
    os.rename(new, out)
    shutil.rmtree(aside, ignore_errors=True)


def fsync_tree(folder: Path):
    """fsync every file under ``folder``: a filesystem may report a write error (ENOSPC) only then."""
    for p in folder.rglob("*"):
        if p.is_file():
            fd = os.open(p, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
