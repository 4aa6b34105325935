"""Files between stages: written atomically and durably, read back with integrity checks.

A job killed half-way never leaves a file that looks complete (a temporary beside the
target, fsynced, renamed on success, then the folder fsynced so the rename survives a
power cut; stale temporaries of a killed run are removed by the next write of the same
file). A failed write (disk full, I/O error) is a WriteError naming the file and saying
what happened, and leaves no temporary. Parquet files carry page checksums that every
read verifies; .npy files end with a SHA-256 trailer (write_npy) that read_npy verifies;
any file that cannot be read becomes a DataError naming it.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from krocktrav.errors import DataError, KrockError, MissingFileError, WriteError


def _fsync_dir(folder: Path) -> None:
    """Make a rename in `folder` durable (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as e:  # some filesystems refuse fsync on a folder: nothing to do
        if e.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


def _why(e: OSError, folder: Path) -> str:
    """What happened, in words: 'no space left on device' for a full disk."""
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        return "no space left on device"
    if e.errno is None:
        # numpy's tofile reports a short write without errno ("N requested and M written").
        try:
            if shutil.disk_usage(folder).free == 0:
                return f"no space left on device ({e})"
        except OSError:
            pass
    return str(e)  # with the errno and the file it concerns: "[Errno 5] Input/output error: ..."


def _nearly_full(folder: Path) -> bool:
    """Under 1 MiB free where `folder` is (the failed write's temporary still there)."""
    try:
        return shutil.disk_usage(folder).free < 1 << 20
    except OSError:
        return False


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside `path`; move it into place only on success.

    The temporary is fsynced before the rename and the folder after it; an OSError on the
    way becomes a WriteError naming `path` (the temporary is removed either way)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # Leftovers of a killed writer of this same file (Snakemake runs one job per output).
        for stale in path.parent.glob(f".{glob.escape(path.name)}.*.part"):
            stale.unlink(missing_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
        os.close(fd)
    except OSError as e:
        raise WriteError.of(path, _why(e, path.parent), e) from e
    tmp = Path(tmp)
    try:
        yield tmp
        # mkstemp makes 0600 files; give the result the usual permissions.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())  # the data on disk before the name points at it
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except KrockError:
        raise  # already names its file (an input the body read, say)
    except OSError as e:
        raise WriteError.of(path, _why(e, path.parent), e) from e
    except Exception as e:
        # Writers outside Python's io report a full disk their own way (foxglove's MCAP
        # writer: RuntimeError "I/O error from writing"): name it when the disk is full.
        if _nearly_full(path.parent):
            raise WriteError.of(
                path, f"no space left on device ({type(e).__name__}: {e})", e, errno.ENOSPC
            ) from e
        raise
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


def write_json(path: str | os.PathLike, obj: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True) + "\n")


def read_json(path: str | os.PathLike) -> Any:
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: file does not exist")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DataError(f"{path}: not valid JSON ({e})") from e


# write_npy's trailer after the array: b"KROCKTRAV-SHA256 " + 64 hex digits + b"\n", the
# SHA-256 of every byte before it. np.load ignores bytes after the data, so the file stays
# a plain .npy for numpy and other tools; a trailer (not a sidecar file) travels with the
# file through Snakemake's shadow folders, which move only declared outputs.
NPY_TRAILER = b"KROCKTRAV-SHA256 "
_TRAILER_LEN = len(NPY_TRAILER) + 64 + 1


def npy_checksum(path: str | os.PathLike) -> str:
    """Verify a .npy file's SHA-256 trailer; return its hex digest (DataError if wrong)."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: file does not exist")
    size = path.stat().st_size
    with open(path, "rb") as f:
        if size < _TRAILER_LEN:
            raise DataError(f"{path}: not a krocktrav .npy file ({size} bytes, no checksum)")
        f.seek(size - _TRAILER_LEN)
        trailer = f.read(_TRAILER_LEN)
        if not (trailer.startswith(NPY_TRAILER) and trailer.endswith(b"\n")):
            raise DataError(
                f"{path}: no SHA-256 trailer (truncated, or not written by "
                "krocktrav.files.write_npy); rerun the job that makes it"
            )
        expected = trailer[len(NPY_TRAILER) : -1].decode("ascii", "replace")
        f.seek(0)
        h = hashlib.sha256()
        left = size - _TRAILER_LEN
        while left:
            chunk = f.read(min(left, 1 << 20))
            if not chunk:
                break
            h.update(chunk)
            left -= len(chunk)
    if h.hexdigest() != expected:
        raise DataError(
            f"{path}: checksum mismatch (SHA-256 {h.hexdigest()[:12]}..., the file says "
            f"{expected[:12]}...): the file is corrupt; delete it and rerun the job"
        )
    return expected


def read_npy(path: str | os.PathLike, mmap: bool = False) -> np.ndarray:
    """A .npy array (memory-mapped if asked), its checksum verified first; a missing,
    corrupt or truncated file names itself."""
    path = Path(path)
    npy_checksum(path)
    try:
        return np.load(path, mmap_mode="r" if mmap else None, allow_pickle=False)
    except (ValueError, OSError, EOFError) as e:
        raise DataError(f"{path}: not a readable .npy array ({e})") from e


def read_parquet(path: str | os.PathLike, columns: list[str] | None = None):
    """A Parquet file as a pandas DataFrame, its page checksums verified."""
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: file does not exist")
    try:
        table = pq.read_table(path, columns=columns, page_checksum_verification=True)
        return table.to_pandas()
    except (OSError, ValueError, KeyError) as e:  # pyarrow raises ArrowInvalid, OSError...
        raise DataError(f"{path}: not a readable Parquet file ({type(e).__name__}: {e})") from e


class _Hashing:
    """A write-only file that hashes what goes through it. Not a real file object, so
    np.save writes through .write (a full disk is then OSError ENOSPC, not tofile's
    errno-less short write)."""

    def __init__(self, f: BinaryIO) -> None:
        self.f, self.h = f, hashlib.sha256()

    def write(self, b: bytes) -> int:
        self.h.update(b)
        return self.f.write(b)


def write_npy(path: str | os.PathLike, array: np.ndarray) -> None:
    """Save an array as .npy, atomically, with a SHA-256 trailer that read_npy checks."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            out = _Hashing(f)
            np.save(out, np.ascontiguousarray(array), allow_pickle=False)
            f.write(NPY_TRAILER + out.h.hexdigest().encode("ascii") + b"\n")


def write_parquet(path: str | os.PathLike, table) -> None:
    """Write a pandas DataFrame or pyarrow Table; same rows give the same bytes."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not isinstance(table, pa.Table):
        table = pa.Table.from_pandas(table, preserve_index=False)
    with atomic_path(path) as tmp:
        # No pandas metadata: it embeds nothing variable, but keeps files lean.
        pq.write_table(
            table.replace_schema_metadata(None),
            tmp,
            compression="zstd",
            write_page_checksum=True,  # verified by read_parquet: bit rot is an error
        )
