"""Work in chunks: saved as they finish, resumed after an interruption, local or on Dask.

Work is split into chunks that are pure functions of a picklable spec and a chunk index, so a
chunk computes the same bits in-process, on a local Dask cluster or on a remote one.  Each
finished chunk is saved atomically (``.npz``) next to a manifest of the spec; a run that is
interrupted and started again with the same spec computes only the missing chunks.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import hashlib
import io
import json
import os
import shutil
import threading
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from motorcap._io import atomic_write_bytes, atomic_write_text, check_output_folder, mark_folder
from motorcap.exceptions import (
    InvalidParameterError,
    MotorcapError,
    OutputExistsError,
    OutputPathError,
)


class ChunkedSpec(Protocol):
    """A frozen dataclass describing chunked work (a map's or a sweep's spec)."""

    @property
    def chunks(self) -> int: ...


class ChunkStoreError(MotorcapError):
    """A chunk could not be written (disk full...); completed chunks are kept."""


def _fields(spec: ChunkedSpec) -> dict[str, Any]:
    fields: dict[str, Any] = dataclasses.asdict(spec)  # type: ignore[call-overload]
    return fields


def spec_digest(spec: ChunkedSpec) -> str:
    text = json.dumps({"type": type(spec).__name__, **_fields(spec)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --- chunk store and execution -----------------------------------------------------------------
class ChunkStore:
    """Finished chunks of one spec in ``folder/chunks``: ``chunk_00000.npz`` and ``spec.json``.

    A folder of another spec (another run, or another command) is refused, or with ``force``
    removed whole; half-written files a killed run left are removed (the caller holds the
    folder's claim, so no live run is writing them)."""

    def __init__(self, folder: Path, spec: ChunkedSpec, force: bool = False) -> None:
        self.folder = folder / "chunks"
        self.digest = spec_digest(spec)
        manifest = self.folder / "spec.json"
        if os.path.islink(folder) or (folder.exists() and not folder.is_dir()):
            raise OutputPathError(folder, "exists and is not a folder (or is a symbolic link); give a new folder")
        if folder.exists() and not manifest.exists() and any(folder.iterdir()):
            if not force:
                raise OutputExistsError(folder)
            check_output_folder(folder, force=True)  # --force replaces only a folder motorcap wrote
            shutil.rmtree(folder)
        if manifest.exists():
            old = json.loads(manifest.read_text()).get("digest")
            if old != self.digest:
                if not force:
                    raise MotorcapError(f"{folder} holds chunks of a different run (spec {old}); choose another "
                                        "--out or pass --force to start over")
                shutil.rmtree(folder)  # the whole earlier run: its results never mix with this one's
        for part in [*folder.glob(".*.part"), *self.folder.glob(".*.part")] if folder.exists() else []:
            with contextlib.suppress(OSError):  # a killed run's half-written file (the caller holds the claim)
                part.unlink()
        self.folder.mkdir(parents=True, exist_ok=True)
        self._saved: dict[int, dict[str, np.ndarray]] = {}  # what this run saved, read back without the disk
        mark_folder(folder)
        atomic_write_text(manifest, json.dumps({"digest": self.digest, "spec": _fields(spec)}, indent=2, default=list))

    def path(self, i: int) -> Path:
        return self.folder / f"chunk_{i:05d}.npz"

    def done(self, i: int) -> bool:
        """Whether chunk ``i`` is saved whole (a truncated or corrupt file is recomputed)."""
        return self.path(i).is_file() and zipfile.is_zipfile(self.path(i))

    def save(self, i: int, arrays: dict[str, np.ndarray]) -> None:
        buf = io.BytesIO()
        np.savez(buf, **arrays)  # type: ignore[arg-type]
        try:
            atomic_write_bytes(self.path(i), buf.getvalue())
        except OSError as exc:
            why = "disk full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
            raise ChunkStoreError(f"could not write chunk {i} to {self.folder}: {why}; the completed chunks are "
                                  "kept there; free space and run the same command again to resume") from None
        for a in arrays.values():
            a.setflags(write=False)
        self._saved[i] = arrays

    def load(self, i: int) -> dict[str, np.ndarray]:
        """Chunk ``i``'s arrays (read-only when this store saved them: then not read from the disk)."""
        if i in self._saved:
            return dict(self._saved[i])
        try:
            with np.load(self.path(i)) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            with contextlib.suppress(OSError):
                self.path(i).unlink()
            raise ChunkStoreError(f"chunk {i} in {self.folder} was unreadable ({type(exc).__name__}) and was "
                                  "removed; run the same command again to recompute it") from None


def connect(workers: int | None = None, scheduler: str | None = None, timeout_s: float = 5.0) -> Any:
    """A Dask client: a local cluster of ``workers`` processes, or the scheduler at ``scheduler``."""
    if workers is not None and scheduler is not None:
        raise InvalidParameterError("--workers/--scheduler", (workers, scheduler), "give one of them")
    try:
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover
        raise MotorcapError("Dask is not installed; pip install 'motorcap[dask]'") from None
    if scheduler is not None:
        from distributed.comm.addressing import get_address_host_port

        try:  # a malformed address never reaches Client (whose failed half would hang at exit)
            get_address_host_port(scheduler)
        except ValueError as exc:
            raise InvalidParameterError("--scheduler", scheduler, f"not a scheduler address ({exc}); give "
                                        "tcp://HOST:PORT") from None
        try:
            return Client(scheduler, timeout=f"{timeout_s}s", set_as_default=False)  # never dask's default
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise MotorcapError(f"cannot reach the Dask scheduler at {scheduler!r} within {timeout_s:g} s "
                                f"({type(exc).__name__}); check the address or use --workers N") from None
    if workers is None or workers < 1:
        raise InvalidParameterError("--workers", workers, "must be >= 1")
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return Client(cluster, set_as_default=False)


Runner = Callable[[Callable[[int], None], list[int]], None]


def in_order(work: Callable[[int], None], items: list[int]) -> None:
    """``work(i)`` for each of ``items`` in turn, on this thread."""
    for i in items:
        work(i)


def run_chunks(fn: Callable[[Any, int], dict[str, np.ndarray]], spec: ChunkedSpec, store: ChunkStore, *,
               client: Any = None, progress: Callable[[int, int], Any] = lambda done, total: None,
               stop_after: int | None = None, runner: Runner = in_order) -> list[int]:
    """Compute the chunks ``store`` lacks, saving each as it finishes; returns those computed (in order).

    Without ``client`` the first missing chunk is computed alone (it loads the robot and its
    kernels), then ``runner(work, chunks)`` runs the others: :func:`in_order`, or threads (the
    command line's :func:`motorcap.dynamics.threads.in_pieces`; ``fn`` must then release the GIL
    for most of its work, as numpy and the kernels do).  A chunk's values do not depend on the
    thread that computes it.  ``stop_after`` (tests) interrupts the run after that many chunks,
    like a kill.
    """
    total = spec.chunks
    missing = [i for i in range(total) if not store.done(i)]
    computed: list[int] = []
    progress(total - len(missing), total)
    if client is None:
        lock = threading.Lock()

        def work(i: int) -> None:
            store.save(i, fn(spec, i))
            with lock:
                computed.append(i)
                progress(total - len(missing) + len(computed), total)
                if stop_after is not None and len(computed) >= stop_after:
                    raise KeyboardInterrupt

        if missing:
            work(missing[0])
            runner(work, missing[1:])
        return sorted(computed)
    from distributed import as_completed

    futures = {client.submit(fn, spec, i, pure=False, key=f"{fn.__name__}-{store.digest}-{i}"): i for i in missing}
    try:
        for fut in as_completed(list(futures), loop=client.loop):  # the client's loop: never dask's default client
            i = futures[fut]
            store.save(i, fut.result())
            computed.append(i)
            progress(total - len(missing) + len(computed), total)
            if stop_after is not None and len(computed) >= stop_after:
                raise KeyboardInterrupt
    finally:
        client.cancel(list(futures))
    return computed
