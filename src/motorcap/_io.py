"""Writing outputs safely: atomically, only where motorcap may write, one run at a time.

* Files are written to a temporary file in the same folder, synced and renamed: a killed run
  leaves the old file or the new one, never half.  Errors name the user's path, not the
  temporary one.
* An output path that exists must be what motorcap writes there: a regular file for a file
  output, a folder motorcap wrote (it holds :data:`MARKER`) for a folder output that
  ``--force`` may replace.  Symlinks, devices, FIFOs and sockets are refused.
* A folder output is *claimed* for the run by an exclusive lock file beside it holding the
  process id, so a concurrent run to the same ``--out`` is refused instead of clobbered; a
  claim or staging folder of a dead process is removed by the next run.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from motorcap.exceptions import OutputExistsError, OutputPathError

MARKER = ".motorcap-output"  # inside every folder motorcap writes


MAX_INPUT_BYTES = 64 * 1024 * 1024


def input_problem(path: str | Path, max_bytes: int = MAX_INPUT_BYTES) -> str | None:
    """Why ``path`` cannot be read as an input file (missing, a folder, a FIFO or device that
    could block forever, too large), or None when it is a regular file of sane size."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "file not found"
    except OSError as exc:
        return f"cannot read: {exc.strerror}"
    if stat.S_ISDIR(st.st_mode):
        return "is a directory, expected a file"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a FIFO, device or socket); give a file"
    if st.st_size > max_bytes:
        return f"file larger than {max_bytes // 2**20} MiB"
    return None


def permission_bits(directory: bool = False) -> int:
    """The mode a new file (or folder) gets under the current umask."""
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file in the same folder and a rename."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (same-folder temporary file, fsync, rename)."""
    path = Path(path)
    check_output_file(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    try:
        os.fchmod(fd, permission_bits())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise
    return path


def check_output_file(path: str | Path) -> None:
    """Refuse a file output that exists and is not a regular file, or whose folder is missing."""
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputPathError(path, f"cannot be checked ({exc.strerror})") from None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise OutputPathError(path, "is a symbolic link; give the real path")
        if not stat.S_ISREG(st.st_mode):
            kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device, FIFO or socket)"
            raise OutputPathError(path, f"exists and is {kind}; give a file path")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputPathError(path, f"its folder {parent} does not exist")


def check_output_folder(path: str | Path, force: bool) -> None:
    """Refuse a folder output that cannot be (re)written: an existing one without ``force``,
    one that motorcap did not write (no :data:`MARKER`), a symlink, not a folder, or the
    current folder or one above it."""
    path = Path(path)
    if os.path.islink(path):
        raise OutputPathError(path, "is a symbolic link; give the real path")
    if not path.exists():
        parent = path.parent if str(path.parent) else Path(".")
        if parent.exists() and not parent.is_dir():
            raise OutputPathError(path, f"{parent} is not a folder")
        return
    if not path.is_dir():
        raise OutputPathError(path, "exists and is not a folder")
    here = Path.cwd().resolve()
    real = path.resolve()
    if real == here or real in here.parents or real == Path.home().resolve():
        raise OutputPathError(path, "is the current folder, one above it or the home folder; choose a new folder")
    if not force:
        raise OutputExistsError(path)
    if not (path / MARKER).is_file():
        raise OutputPathError(path, f"exists and was not written by motorcap (no {MARKER} inside), so --force will "
                                    "not replace it; choose a new folder")


def mark_folder(folder: Path, by: str = "") -> None:
    """Put :data:`MARKER` in a folder motorcap writes, naming the command (``by``) when given."""
    (folder / MARKER).write_text(f"written by motorcap{' ' + by if by else ''}; --force may replace this folder\n")


def written_by(folder: str | Path) -> str | None:
    """The command named in ``folder``'s :data:`MARKER` (``""`` when none is named), or None when
    ``folder`` is not a folder motorcap wrote."""
    path = Path(folder) / MARKER
    if os.path.islink(folder) or not path.is_file():
        return None
    try:
        first = path.read_text(encoding="utf-8", errors="replace")[:200].split(";")[0]
    except OSError:
        return None
    return first.removeprefix("written by motorcap").strip()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_dead_staging(out: Path) -> list[Path]:
    """Remove staging folders ``.NAME.PID.*.part`` (and old copies) of dead processes beside
    ``out``; returns what was removed."""
    parent = out.parent if str(out.parent) else Path(".")
    removed: list[Path] = []
    if not parent.is_dir():
        return removed
    for p in parent.glob(f".{out.name}.*.part"):
        parts = p.name[len(out.name) + 2:].split(".")
        if parts and parts[0].isdigit() and not _alive(int(parts[0])) and p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


@contextlib.contextmanager
def claim(out: str | Path) -> Iterator[Path]:
    """Hold ``out`` for this process: an exclusive lock file ``.NAME.lock`` beside it with the
    pid.  A claim of a live process is refused; one of a dead process is taken over."""
    out = Path(out)
    parent = out.parent if str(out.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    lock = parent / f".{out.name}.lock"
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or "0")
            except (OSError, ValueError):
                pid = 0
            if pid == os.getpid():  # this process holds it already (a nested claim)
                yield out
                return
            if pid and _alive(pid):
                raise OutputPathError(out, f"another motorcap run (process {pid}) is writing it; wait for it or "
                                           "choose another --out") from None
            with contextlib.suppress(OSError):
                lock.unlink()
            continue
        with os.fdopen(fd, "w") as fh:
            fh.write(str(os.getpid()))
        break
    else:
        raise OutputPathError(out, f"its lock {lock} cannot be taken")
    try:
        yield out
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()


def staging_folder(out: Path) -> Path:
    """A new hidden folder beside ``out`` to build it in, named with this process id."""
    parent = out.parent if str(out.parent) else Path(".")
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.{os.getpid()}.", suffix=".part", dir=parent))


def publish_folder(tmp: Path, out: Path, force: bool, by: str = "") -> None:
    """Put the finished staging folder ``tmp`` in place of ``out`` (marked as motorcap's, by the
    command ``by``): the old ``out`` (one motorcap wrote, with ``force``) is swapped out whole,
    never mixed."""
    mark_folder(tmp, by)
    os.chmod(tmp, permission_bits(directory=True))
    if out.exists():
        check_output_folder(out, force)  # it may have appeared while this run computed
        old = out.with_name(f".{out.name}.{os.getpid()}.old.part")
        shutil.rmtree(old, ignore_errors=True)
        os.replace(out, old)
        os.replace(tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, out)


@contextlib.contextmanager
def staged_folder(out: str | Path, force: bool, by: str = "") -> Iterator[Path]:
    """Build the folder ``out`` whole: refused up front if it cannot be (re)written
    (:func:`check_output_folder`), claimed for the run, built in a hidden staging folder beside it
    (yielded) and swapped in when the block ends (:func:`publish_folder`, marked as written by
    ``by``); a block that fails leaves nothing.  Staging folders of dead runs are removed."""
    out = Path(out)
    check_output_folder(out, force)
    with claim(out):
        remove_dead_staging(out)
        tmp = staging_folder(out)
        try:
            yield tmp
            publish_folder(tmp, out, force, by)
        except BaseException:
            with contextlib.suppress(OSError):
                shutil.rmtree(tmp)
            raise
