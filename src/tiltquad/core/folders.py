"""Writing results so that nothing computed is lost: output folders checked before any work, atomic writes,
and a fallback folder when the one asked for fails after the work was done."""

import os
import tempfile
from pathlib import Path

from .errors import UserError


class OutputError(OSError):
    """Results could not be written where asked; ``saved`` lists where they were saved instead."""

    def __init__(self, message, saved=()):
        super().__init__(message)
        self.saved = list(saved)


def prepare_dir(path, what="--out"):
    """The folder ``path``, created if need be, checked writable now (before any work).

    Raises
    ------
    UserError
        Naming ``what``: the path is a file, cannot be created, or cannot be written.
    """
    p = Path(path)
    try:
        if p.exists() and not p.is_dir():
            raise UserError(f"{what}: {p} exists and is not a folder")
        p.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".tiltquad-write-test-", dir=p)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UserError(f"{what}: cannot write in {p} ({exc.strerror or exc})") from None
    return p


def prepare_file(path, what="--out", suffixes=None):
    """The file ``path`` to be written later: its folder created and checked writable now, and the
    path itself not a folder. ``suffixes``: the endings allowed (e.g. ``(".gif", ".mp4")``).

    Raises
    ------
    UserError
        Naming ``what`` and the reason.
    """
    p = Path(path)
    try:
        folder = p.is_dir()
    except OSError as exc:  # a name too long, a path through a file
        raise UserError(f"{what}: cannot write {p} ({exc.strerror or exc})") from None
    if folder:
        raise UserError(f"{what}: {p} is a folder; give a file name")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise UserError(f"{what}: must end in {' or '.join(suffixes)}, got {p}")
    prepare_dir(p.parent if str(p.parent) else ".", what)
    return p


def fallback_dir():
    """A fresh folder for results that could not be written where asked (under the system's temporary folder)."""
    return Path(tempfile.mkdtemp(prefix="tiltquad-saved-"))


def write_atomic(path, write):
    """Call ``write(tmp_path)`` then move the file into place, so that ``path`` is either whole or absent.

    The temporary file keeps ``path``'s suffix (numpy and matplotlib choose the format by it).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.part-{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    return path


def check_places(out_dir, files=(), folders=(), owner="command", what="--out"):
    """Refuse (:class:`UserError` naming ``what``) a folder standing where ``owner`` will write one of
    ``files``, or a file where it keeps one of ``folders``: found before any work, where writing
    them would fail after it."""
    out = Path(out_dir)
    for name in files:
        if (out / name).is_dir():
            raise UserError(f"{what}: {out / name} is a folder where the {owner} keeps a file; move it away")
    for name in folders:
        if (out / name).exists() and not (out / name).is_dir():
            raise UserError(f"{what}: {out / name} is a file where the {owner} keeps its {name} folder; move it away")


def drop_stale(out_dir, names, writers, why):
    """Remove each file of ``names`` in ``out_dir`` that ``writers`` will not write again (an earlier run's, which
    would stand beside this run's files as if this run wrote it), saying so on stderr with ``why``; returns
    the paths removed."""
    import sys

    removed = []
    for name in names:
        stale = Path(out_dir) / name
        if name not in writers and stale.is_file():
            stale.unlink()
            removed.append(stale)
            print(f"removed {stale}: an earlier run's, and this run wrote none ({why})", file=sys.stderr)
    return removed


def save_files(writers, out_dir):
    """Write each ``name -> write(path)`` into ``out_dir``; any that fails goes to a fallback folder instead.

    Returns the paths written. Raises :class:`OutputError` (after saving everything it could) if a
    file had to go elsewhere; its message says what failed and where the files are.
    """
    written, failed = [], []
    for name, write in writers.items():
        try:
            written.append(write_atomic(Path(out_dir) / name, write))
        except OSError as exc:
            failed.append((name, write, exc))
    if not failed:
        return written
    spare = fallback_dir()
    saved = []
    for name, write, _ in failed:
        try:
            saved.append(write_atomic(spare / name, write))
        except OSError:
            pass
    name, _, exc = failed[0]
    raise OutputError(f"could not write {Path(out_dir) / name} ({exc.strerror or exc}); saved "
                      + (", ".join(str(p) for p in saved) if saved else "nothing: the fallback failed too"),
                      written + saved)
