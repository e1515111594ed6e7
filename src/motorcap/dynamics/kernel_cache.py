"""The on-disk cache of generated kernel modules, and its safety rules.

A generated module (LLVM IR, ``lanes_<digest>.ll``) is written once per structure and
algorithm under the user's cache folder (``$MOTORCAP_CACHE``, else ``$XDG_CACHE_HOME/motorcap``,
else ``~/.cache/motorcap``, each ``/kernels``), and its object code once per CPU beside it
(``lanes_<digest>.<host>.o``, :func:`motorcap.dynamics.native.host`), with a checksum.
motorcap runs code only from a folder owned by the user and writable by nobody else;
otherwise it falls back to a private temporary folder.  Each module records the motorcap
version that wrote it; object code that fails its checksum or does not load is rebuilt once,
with a :class:`CacheWarning`.

An index (``index_<digest>.json``, :func:`read_index`) remembers, per structure and algorithm
and per version of the code generator, which module is its kernel and the layout of its
parameter vector, so a warm start links the cached object code without tracing the algorithm
again (a tenth of a second per robot).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import re
import shutil
import stat
import tempfile
import warnings
from pathlib import Path
from typing import Any

from motorcap._io import atomic_write_bytes, atomic_write_text
from motorcap.exceptions import MotorcapError

_MAGIC = b"motorcap kernel object 2\n"  # then the SHA-256 binding, then the code (see _binding)
_OLD_MAGIC = b"motorcap kernel object\n"  # the format before the binding checksum
_ELF_MACHINES = {"x86_64": 62, "amd64": 62, "aarch64": 183, "arm64": 183, "ppc64le": 21, "s390x": 22}


class CacheWarning(UserWarning):
    """A generated kernel in the cache was unreadable and was rebuilt."""


def cache_dir() -> Path:
    """Where generated kernel modules live: ``$MOTORCAP_CACHE/kernels``, else
    ``$XDG_CACHE_HOME/motorcap/kernels``, else ``~/.cache/motorcap/kernels``."""
    env = os.environ.get("MOTORCAP_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "motorcap"
    return base / "kernels"


def _fallback_dir() -> Path:
    return Path(tempfile.gettempdir()) / f"motorcap-{os.getuid()}" / "kernels"


def unsafe_folder(folder: Path) -> str | None:
    """Why ``folder`` must not hold code motorcap imports (None when it is safe): it must be
    owned by this user and writable by nobody else; so must the folder that holds it when
    that is in the shared temp folder."""
    checks = [folder]
    if folder.parent.parent == Path(tempfile.gettempdir()):
        checks.append(folder.parent)
    for f in checks:
        try:
            st = os.lstat(f)
        except OSError as exc:
            return f"{f}: {exc.strerror}"
        if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
            return f"{f} is not a plain folder"
        if st.st_uid != os.getuid():
            return f"{f} belongs to another user (uid {st.st_uid})"
        if st.st_mode & 0o022:
            return f"{f} is writable by others (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def _private_folder(folder: Path) -> str | None:
    """Create ``folder`` (mode 700) if needed; why it cannot be used, or None."""
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        return f"{folder}: {exc.strerror}"
    return unsafe_folder(folder)


def _files(path: Path) -> list[Path]:
    """A generated module's files: its IR and the object code built from it for every CPU (for
    a module left by an earlier motorcap, which wrote numba source: numba's cache of it)."""
    return [path, *path.parent.glob(f"{path.stem}.*.o"), *path.parent.glob(f"__pycache__/{path.stem}.*")]


def _remove_module(path: Path) -> None:
    for f in _files(path):
        with contextlib.suppress(OSError):
            f.unlink()


def _object_path(path: Path, host: str) -> Path:
    return path.with_name(f"{path.stem}.{host}.o")


def regular_file(path: Path) -> bool:
    """Whether ``path`` is a plain file (not a FIFO, device, folder or link), without opening it."""
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _binding(path: Path, host: str, code: bytes) -> bytes:
    """The SHA-256 that ties object code to the IR module it was built from and to the CPU: object
    code copied from another module, another CPU's, or any bytes with a checksum of their own fail it."""
    ir = path.read_bytes() if regular_file(path) else b""
    return hashlib.sha256(hashlib.sha256(ir).digest() + host.encode() + b"\0" + code).digest()


def _plausible_object(code: bytes) -> bool:
    """An ELF relocatable object of 64 bits for this machine: what LLVM emits here (the linker is
    never handed anything else, which it might crash on)."""
    machine = _ELF_MACHINES.get(platform.machine().lower())
    return (len(code) > 64 and code[:4] == b"\x7fELF" and code[4] == 2 and int.from_bytes(code[16:18], "little") == 1
            and (machine is None or int.from_bytes(code[18:20], "little") == machine))


def read_object(path: Path, host: str) -> bytes | None:
    """The object code for the CPU ``host`` cached beside the module ``path``; None when there is
    none, or when it is not one this build wrote for this module and CPU (a failed binding
    checksum, not an ELF object of this machine; then with a :class:`CacheWarning`: it is
    rebuilt).  Anything but a plain file there is never opened."""
    obj = _object_path(path, host)
    if not os.path.lexists(obj):
        return None  # not built yet on this CPU
    data = b""
    if regular_file(obj):
        with contextlib.suppress(OSError):
            data = obj.read_bytes()
    if data.startswith(_OLD_MAGIC):  # an earlier motorcap's format: rebuilt without a word
        _discard(obj)
        return None
    code = data[len(_MAGIC) + 32:]
    if (data.startswith(_MAGIC) and data[len(_MAGIC):len(_MAGIC) + 32] == _binding(path, host, code)
            and _plausible_object(code)):
        return code
    warnings.warn(f"the cached kernel {obj} failed its checksum; rebuilt it", CacheWarning, stacklevel=3)
    _discard(obj)
    return None


def _discard(path: Path) -> None:
    """Remove what is at ``path`` in the private cache folder (a file, a link, a FIFO, a folder)."""
    with contextlib.suppress(OSError):
        if os.path.isdir(path) and not os.path.islink(path):
            shutil.rmtree(path)
        else:
            path.unlink()


def discard_object(path: Path, host: str) -> None:
    """Remove the object code for ``host`` cached beside the module ``path`` (it did not load)."""
    _discard(_object_path(path, host))


def write_object(path: Path, host: str, code: bytes) -> None:
    """Cache the object code ``code`` for the CPU ``host`` beside the module ``path`` (with its
    binding checksum); a cache that cannot take it is left as it is (the code is compiled on each
    start)."""
    with contextlib.suppress(OSError, MotorcapError):
        atomic_write_bytes(_object_path(path, host), _MAGIC + _binding(path, host, code) + code)


def store(ir: str, symbol: str) -> tuple[Path, str, str]:
    """Write the LLVM IR module ``ir``, which defines the function ``symbol``, to the first safe,
    writable cache folder, its function renamed after the module's digest (``lanes_<digest>``,
    one name per distinct kernel); returns the file, the name and the renamed IR."""
    name = "lanes_" + hashlib.sha256(ir.encode()).hexdigest()[:20]
    ir = ir.replace(f"@{symbol}(", f"@{name}(")
    reasons = []
    for folder in (cache_dir(), _fallback_dir()):
        problem = _private_folder(folder)
        if problem:
            reasons.append(problem)
            continue
        path = folder / f"{name}.ll"
        try:
            if os.path.lexists(path) and not regular_file(path):
                _discard(path)  # a FIFO, a folder or a link where the module belongs: never opened
            if not path.exists() or path.read_text() != ir:
                atomic_write_text(path, ir)
            return path, name, ir
        except (OSError, UnicodeDecodeError, MotorcapError) as exc:
            reasons.append(f"{path}: {exc}")
    raise MotorcapError("no private, writable folder for the generated kernels (" + "; ".join(reasons)
                        + "); set MOTORCAP_CACHE to a folder of your own")


def read_index(key: str) -> tuple[Path, dict[str, Any]] | None:
    """The module and the entry recorded under ``key`` (:func:`write_index`) in a safe cache
    folder, or None when there is none, it is not a JSON object or it names no module of that
    folder (the caller checks the rest and regenerates the kernel when it does not fit).  The
    folder is the one :func:`store` writes to: the first safe one."""
    for folder in (cache_dir(), _fallback_dir()):
        if _private_folder(folder):
            continue
        path = folder / f"index_{key}.json"
        if not regular_file(path):
            return None
        try:
            entry = json.loads(path.read_bytes())
        except (OSError, ValueError):
            return None
        module = entry.get("module") if isinstance(entry, dict) else None
        if not isinstance(module, str) or not re.fullmatch(r"lanes_[0-9a-f]{20}\.ll", module):
            return None
        return folder / module, entry
    return None


def write_index(key: str, module: Path, entry: dict[str, Any]) -> None:
    """Record ``entry`` (JSON) under ``key``, beside the module ``module`` it names; a cache that
    cannot take it is left as it is."""
    path = module.parent / f"index_{key}.json"
    with contextlib.suppress(OSError, MotorcapError):
        if os.path.lexists(path) and not regular_file(path):
            _discard(path)  # a FIFO, a folder or a link where the entry belongs: never opened
        atomic_write_text(path, json.dumps({**entry, "module": module.name}))


def cache_entries() -> list[dict[str, Any]]:
    """The generated modules in the cache folders: path, motorcap version that wrote it, bytes
    (with the object code built from it), and whether it is ``stale`` (numba source written by an
    earlier motorcap, no longer used)."""
    out = []
    for folder in dict.fromkeys((cache_dir(), _fallback_dir())):
        if unsafe_folder(folder):
            continue  # another user's, or one others can write: not ours to list or clear
        for path in sorted([*folder.glob("lanes_*.ll"), *folder.glob("lanes_*.py")]):
            first = []
            if regular_file(path):
                with contextlib.suppress(OSError, UnicodeDecodeError), path.open(encoding="utf-8") as fh:
                    first = [fh.readline().rstrip("\n")]
            version = next((x.split("motorcap ", 1)[1].strip() for x in first
                            if x.startswith(("; motorcap ", "# motorcap "))), "unknown")
            size = sum(f.stat().st_size for f in _files(path) if f.exists())
            out.append({"path": str(path), "motorcap_version": version, "bytes": size,
                        "stale": path.suffix == ".py"})  # numba source of an earlier motorcap: unused
    return out


def check_clearable() -> None:
    """Refuse (:class:`MotorcapError`) when the cache folder exists but is not this user's private
    one: motorcap removes files only from a folder of the user's own (as it loads only from one)."""
    folder = cache_dir()
    problem = unsafe_folder(folder) if os.path.lexists(folder) else None
    if problem:
        raise MotorcapError(f"not clearing the kernel cache: {problem}; motorcap only removes files from a folder "
                            "of your own (set MOTORCAP_CACHE to yours)")


def clear_cache() -> int:
    """Remove every generated module and its compiled code; returns how many modules
    (:func:`check_clearable` first)."""
    check_clearable()
    entries = cache_entries()
    for e in entries:
        _remove_module(Path(e["path"]))
    for folder in dict.fromkeys((cache_dir(), _fallback_dir())):
        if not unsafe_folder(folder):
            for index in folder.glob("index_*.json"):
                _discard(index)
    return len(entries)
