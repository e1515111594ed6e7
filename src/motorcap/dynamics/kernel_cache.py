"""The on-disk cache of generated kernel modules, and its safety rules.

A generated module is written once per structure and algorithm under the user's cache folder
(``$MOTORCAP_CACHE``, else ``$XDG_CACHE_HOME/motorcap``, else ``~/.cache/motorcap``, each
``/kernels``) and compiled by numba with its own on-disk cache next to it.  motorcap imports
code only from a folder owned by the user and writable by nobody else; otherwise it falls
back to a private temporary folder.  Each module records the motorcap version that wrote it;
one that cannot be loaded is rebuilt once, with a :class:`CacheWarning`.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.util
import os
import stat
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

from motorcap._io import atomic_write_text
from motorcap.exceptions import MotorcapError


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


def _remove_module(path: Path) -> None:
    """A generated module and numba's cache files of it."""
    for f in [path, *path.parent.glob(f"__pycache__/{path.stem}.*")]:
        with contextlib.suppress(OSError):
            f.unlink()


def _exec(name: str, path: Path) -> Any:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def load(source: str) -> tuple[Any, Path]:
    """Import the generated ``source`` from the first safe, writable cache folder; a cached
    module that cannot be loaded (corrupt, stale numba cache) is rebuilt once, with a warning."""
    digest = hashlib.sha256(source.encode()).hexdigest()[:20]
    name = f"lanes_{digest}"
    reasons = []
    for folder in (cache_dir(), _fallback_dir()):
        problem = _private_folder(folder)
        if problem:
            reasons.append(problem)
            continue
        path = folder / f"{name}.py"
        try:
            if not path.exists() or path.read_text() != source:
                atomic_write_text(path, source)
            break
        except (OSError, UnicodeDecodeError) as exc:
            reasons.append(f"{path}: {exc}")
    else:
        raise MotorcapError("no private, writable folder for the generated kernels (" + "; ".join(reasons)
                            + "); set MOTORCAP_CACHE to a folder of your own")
    if name in sys.modules:
        return sys.modules[name], path
    try:
        return _exec(name, path), path
    except Exception as exc:  # a corrupt or stale entry: rebuild it once
        warnings.warn(f"the cached kernel {path} could not be loaded ({type(exc).__name__}); rebuilt it",
                      CacheWarning, stacklevel=2)
        _remove_module(path)
        atomic_write_text(path, source)
        try:
            return _exec(name, path), path
        except Exception as exc2:
            raise MotorcapError(f"the generated kernel {path} cannot be loaded ({type(exc2).__name__}: {exc2}); "
                                "run `motorcap cache clear` and try again") from None


def cache_entries() -> list[dict[str, Any]]:
    """The generated modules in the cache folders: path, motorcap version that wrote it, bytes
    (with numba's compiled code)."""
    out = []
    for folder in dict.fromkeys((cache_dir(), _fallback_dir())):
        for path in sorted(folder.glob("lanes_*.py")):
            try:
                first = path.read_text().splitlines()[:2]
            except (OSError, UnicodeDecodeError):
                first = []
            version = next((x.split("motorcap ", 1)[1].strip() for x in first if x.startswith("# motorcap ")),
                           "unknown")
            size = sum(f.stat().st_size for f in [path, *folder.glob(f"__pycache__/{path.stem}.*")] if f.exists())
            out.append({"path": str(path), "motorcap_version": version, "bytes": size})
    return out


def clear_cache() -> int:
    """Remove every generated module and its compiled code; returns how many modules."""
    entries = cache_entries()
    for e in entries:
        _remove_module(Path(e["path"]))
    return len(entries)
