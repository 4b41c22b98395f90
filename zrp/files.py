"""Writing output files: whole or not at all, never onto an input.

Every file zrp writes goes through this module:

- :func:`write_atomically` writes one file to a temporary name in the target's directory and
  renames it into place, so a reader (or a kill at any moment) sees the old file or the new one,
  never a half-written one. The new file's permissions follow the umask (a replaced file keeps
  its own), and errors name the target, never the temporary file.
- :func:`write_files` places several files in a directory the user shares with other files
  (``zrp example --out DIR``): all are written first, then renamed with SIGINT and SIGTERM held
  back, so an interrupt leaves all of them or none.
- :func:`replace_directory` replaces a directory that a run owns (``zrp validate --report DIR``)
  as a unit: the new pages are built in a hidden sibling and exchanged with the old directory in
  one atomic ``renameat2(RENAME_EXCHANGE)``. A kill at any write leaves the old report or the new
  one, whole; of two concurrent runs, one run's report stays; pages of an earlier run that this
  run does not write (a model page of another model set) are gone. Files that are not report
  pages (``README.md``) are kept.
- :func:`check_output_file` and :func:`check_output_dir` are called before the work starts: an
  output that is an input (also through a symlink or hard link), or a directory that cannot be
  written, is refused at once.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import glob
import os
import secrets
import shutil
import signal
import stat
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

#: seconds after which a hidden sibling of a report directory is a killed run's leftover (a
#: report takes well under a second to write once rendered)
ABANDONED_AFTER_S = 3600.0
#: names a report directory's owner writes; every other entry is kept when it is replaced
REPORT_PAGE_SUFFIXES = (".html",)
REPORT_DATA_FILES = ("run.json",)


class OutputError(OSError):
    """An output that cannot or must not be written; printed as one line, exit status 2."""


def umask() -> int:
    """The process umask, read without changing it where the system allows."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # no other way to read it; restored at once
    os.umask(mask)
    return mask


def _encode(data: str | bytes, encoding: str) -> bytes:
    return data.encode(encoding) if isinstance(data, str) else bytes(data)


def _temporary_name(directory: Path, suffix: str = ".tmp") -> Path:
    # short, so that the temporary name is valid whenever the target's is (names up to 255)
    return directory / f".zrp-{secrets.token_hex(6)}{suffix}"


def _create(path: Path, data, mode: int | None = None) -> None:
    """Write a new file (never an existing one), 0666 less the umask unless ``mode``; ``data``
    is bytes, or a function writing them to the binary file it is given (a large output
    streamed, never whole in memory)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        if mode is not None:
            os.fchmod(fd, mode)
        if callable(data):
            with os.fdopen(os.dup(fd), "wb") as f:
                data(f)
        else:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)


def _named(exc: OSError, path: Path) -> OSError:
    """The same error, naming the target instead of a temporary file."""
    return OutputError(exc.errno, exc.strerror or str(exc), str(path))


def write_atomically(path: str | os.PathLike, data, *, encoding: str = "utf-8") -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory, renamed.

    A new file gets 0666 less the umask, a replaced file keeps its permission bits. ``str`` is
    written in ``encoding`` exactly as given (no newline translation); ``bytes`` as they are; a
    function is called with the open binary file and writes the content itself.

    Raises:
        OutputError: the file cannot be written (naming ``path``, never the temporary file).
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    blob = data if callable(data) else _encode(data, encoding)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = None
    tmp = _temporary_name(directory)
    try:
        _create(tmp, blob, mode)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise _named(exc, path) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back until the block ends (then they take effect).

    Python-level handlers, not a signal mask: in a process with other threads the kernel hands
    a signal to any thread that does not block it. Outside the main thread this does nothing.
    """
    held = [s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not None]
    if threading.current_thread() is not threading.main_thread() or not held:
        yield
        return
    caught: list[int] = []
    old = {s: signal.signal(s, lambda signum, frame: caught.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(caught):
            signal.raise_signal(s)


def write_files(directory: str | os.PathLike, files: Mapping[str, str | bytes]) -> list[Path]:
    """Write several files into ``directory`` (which must exist): all of them or none.

    Each file is written to a temporary name first; the renames happen with SIGINT and SIGTERM
    held back, and if one fails the files already renamed are put back as they were, so an
    interrupt or an error leaves every old file or every new one.

    Returns:
        The paths written, in the order of ``files``.
    """
    directory = Path(directory)
    temps: dict[Path, Path] = {}
    backups: dict[Path, Path] = {}
    try:
        for name, data in files.items():
            target = directory / name
            temps[target] = _temporary_name(directory)
            try:
                mode = stat.S_IMODE(os.stat(target).st_mode)
            except OSError:
                mode = None
            try:
                _create(temps[target], _encode(data, "utf-8"), mode)
                if mode is not None:
                    backups[target] = _temporary_name(directory)
                    os.link(target, backups[target])
            except OSError as exc:
                raise _named(exc, target) from None
        with signals_held():
            placed: list[Path] = []
            try:
                for target, tmp in temps.items():
                    try:
                        os.replace(tmp, target)
                    except OSError as exc:
                        raise _named(exc, target) from None
                    placed.append(target)
            except BaseException:
                for target in placed:
                    with contextlib.suppress(OSError):
                        if target in backups:
                            os.replace(backups[target], target)
                        else:
                            target.unlink()
                raise
    finally:
        for tmp in [*temps.values(), *backups.values()]:
            with contextlib.suppress(OSError):
                tmp.unlink()
    return list(temps)


def _is_report_file(name: str) -> bool:
    return name.endswith(REPORT_PAGE_SUFFIXES) or name in REPORT_DATA_FILES


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> None:
    """Swap the directory entries ``a`` and ``b`` in one step (Linux ``renameat2``)."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        raise OSError(errno.ENOSYS, "renameat2 is not available") from None
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) != 0:
        code = ctypes.get_errno()
        raise OSError(code, os.strerror(code), str(b))


def _swap_in(new: Path, directory: Path) -> None:
    """Put ``new`` at ``directory``; afterwards ``new`` holds the old directory, or is gone."""
    while True:
        try:
            _exchange(new, directory)
            return
        except FileNotFoundError:
            try:
                os.rename(new, directory)  # no old directory; fails if another run made one
                return
            except OSError as exc:
                if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                    raise
        except OSError as exc:
            if exc.errno not in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
                raise
            # no atomic exchange on this system or file system: two renames, a short window
            old = directory.with_name(f".{directory.name[:32]}.zrp-old-{secrets.token_hex(4)}")
            with signals_held():
                try:
                    os.rename(directory, old)
                except FileNotFoundError:  # no old report to move aside
                    os.rename(new, directory)
                    return
                os.rename(new, directory)
                os.rename(old, new)
            return


def replace_directory(directory: str | os.PathLike, files: Mapping[str, str | bytes]) -> Path:
    """Replace the report directory ``directory`` by one holding ``files``, as a unit.

    The files are written into a hidden sibling directory, together with hard links to the
    entries of the old directory that are not report pages (``*.html``, ``run.json``), which are
    thereby kept; the sibling is then exchanged with ``directory`` atomically and the old one is
    removed. Old report pages that ``files`` does not name are not carried over.

    Returns:
        ``directory``.

    Raises:
        OutputError: the directory or its parent cannot be written (naming ``directory``).
    """
    directory = Path(directory)
    target = Path(os.path.realpath(directory))
    check_output_dir(directory, "report directory")
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        mode = 0o777 & ~umask()
    prefix = f".{target.name[:32]}."
    _remove_abandoned(target.parent, prefix)
    try:
        new = Path(tempfile.mkdtemp(prefix=prefix, suffix=".zrp-new", dir=target.parent))
    except OSError as exc:
        raise _named(exc, directory) from None
    try:
        os.chmod(new, mode)
        if target.is_dir():
            for entry in os.scandir(target):
                if not _is_report_file(entry.name) and entry.name not in files:
                    _keep(Path(entry.path), new / entry.name)
        for name, data in files.items():
            _create(new / name, _encode(data, "utf-8"))
        _swap_in(new, target)
    except OSError as exc:
        shutil.rmtree(new, ignore_errors=True)
        raise _named(exc, directory) from None
    except BaseException:
        shutil.rmtree(new, ignore_errors=True)
        raise
    shutil.rmtree(new, ignore_errors=True)  # now the old report
    return directory


def _remove_abandoned(parent: Path, prefix: str) -> None:
    """Remove the hidden siblings a killed run left (the new report it was building, or the
    old one it had swapped out): none is still in use an hour after it was made."""
    now = time.time()
    for entry in parent.glob(f"{glob.escape(prefix)}*.zrp-new"):
        with contextlib.suppress(OSError):
            if now - entry.lstat().st_mtime > ABANDONED_AFTER_S and entry.is_dir():
                shutil.rmtree(entry)


def _keep(src: Path, dst: Path) -> None:
    """Carry a non-report entry over into the new directory (a hard link where possible)."""
    if src.is_dir() and not src.is_symlink():
        shutil.copytree(src, dst, symlinks=True)
        return
    try:
        os.link(src, dst, follow_symlinks=False)
    except OSError:
        shutil.copy2(src, dst, follow_symlinks=False)


def _nearest_existing(path: Path) -> Path:
    path = Path(os.path.abspath(path))
    while not path.exists() and path.parent != path:
        path = path.parent
    return path


def check_output_dir(directory: str | os.PathLike, what: str = "directory") -> None:
    """Refuse, before any work, a directory that cannot be created or written.

    ``directory`` may exist (then it must be a writable directory whose parent is writable
    too, as :func:`replace_directory` builds the new one beside it) or not (then its nearest
    existing ancestor must be a writable directory).

    Raises:
        OutputError: naming ``directory`` and why.
    """
    directory = Path(directory)
    target = Path(os.path.realpath(directory))
    if target.exists() and not target.is_dir():
        raise OutputError(errno.ENOTDIR, "exists and is not a directory", str(directory))
    if target == Path.cwd() or target in Path.cwd().parents:
        raise OutputError(errno.EINVAL, f"is the working directory or above it; a {what} is "
                          "replaced as a whole: name a directory of its own", str(directory))
    ancestor = _nearest_existing(target.parent)
    if not ancestor.is_dir():
        raise OutputError(errno.ENOTDIR, f"{ancestor} is not a directory", str(directory))
    try:  # a real probe: permissions, read-only file systems, quotas
        os.rmdir(tempfile.mkdtemp(prefix=".zrp-", dir=ancestor))
    except OSError as exc:
        raise OutputError(exc.errno, f"cannot write in {ancestor} ({exc.strerror})",
                          str(directory)) from None


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name one file (also through symlinks and hard links)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_output_file(path: str | os.PathLike, inputs: Iterable[str | os.PathLike] = (),
                      *, force: bool = True) -> None:
    """Refuse, before any work, an output that is one of ``inputs`` or cannot be written.

    Args:
        path: the output file.
        inputs: files the command reads; writing onto one of them is always refused.
        force: whether an existing ``path`` may be replaced.

    Raises:
        OutputError: naming ``path`` and why.
    """
    path = Path(path)
    for src in inputs:
        if same_file(src, path):
            raise OutputError(errno.EEXIST, f"is the input {os.fspath(src)}; refusing to "
                              "overwrite it (name another output file)", str(path))
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise OutputError(errno.ENOENT, f"no such directory {str(directory)!r}", str(path))
    if path.is_dir():
        raise OutputError(errno.EISDIR, "is a directory", str(path))
    if path.exists() and not force:
        raise OutputError(errno.EEXIST, "exists; give --force to replace it", str(path))
    if not os.access(directory, os.W_OK | os.X_OK):
        raise OutputError(errno.EACCES, f"directory {directory} is not writable", str(path))
