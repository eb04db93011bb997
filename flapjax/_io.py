"""The one safe writer of flapjax: every file flapjax writes goes through `atomic_write`.

A write never leaves a half-written file, never follows a link planted at a temporary name,
and never replaces something that is not a regular file:

1. `check_destination` refuses, with a one-line `InputError` naming the path, a destination that
   exists and is not a regular file (a folder, FIFO or device, also through a link), a missing
   folder, a folder that is a file, and a folder that is not writable. Commands call it *before*
   the work, so that a long computation does not end in a refused write.
2. The data go to a temporary file in the destination's folder, created by `tempfile.mkstemp`:
   a random name, opened with `O_CREAT | O_EXCL` (and `O_NOFOLLOW`), so that a file or link
   already at that name, planted or not, makes it pick another name instead of following it.
3. The temporary file is flushed, `fsync`ed and renamed onto the destination with `os.replace`
   (atomic on POSIX: a reader sees the old file or the new one).
4. On any failure, including `KeyboardInterrupt`, the temporary file is removed and the
   destination is untouched.

`check_folder` does the same checks for an output folder that may not exist yet
(`flapjax demo --out`).

Reading has its one helper too: `read_text` refuses a path that is not a regular file (a FIFO
would block, a device never ends), a file over `MAX_READ_BYTES`, and bytes that are not UTF-8,
each with one line naming the file; `excerpt` shortens an offending line for an error message,
so that an error never echoes a whole line of a file it was pointed at.
"""

from __future__ import annotations

import csv
import io
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import InputError

# the process umask, to give a new file the permissions `open` would (mkstemp makes 0600);
# read once at import, because reading it means setting it.
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


#: largest input file `read_text` reads [bytes] (2 GiB): a record this size holds ~100 M rows.
MAX_READ_BYTES = 2 * 1024**3


def read_text(path, what: str = "file") -> str:
    """The text of the regular UTF-8 file `path` (a byte-order mark is dropped).

    Raises a one-line `InputError` naming `path` if it does not exist or cannot be read, is
    not a regular file (checked before opening, and the file is opened non-blocking, so that a
    FIFO never blocks), is larger than `MAX_READ_BYTES`, or is not UTF-8 (latin-1, UTF-16 and
    binary files). `what` names the kind of file in the messages ("record", "mode table").
    """
    path = Path(path)
    try:
        info = os.stat(path)
    except OSError as e:
        raise InputError(f"{path}: cannot read the {what}: {e.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{path}: the {what} is {_kind(info.st_mode)}, not a regular file")
    if info.st_size > MAX_READ_BYTES:
        raise InputError(f"{path}: the {what} is {info.st_size / 1024**3:.1f} GiB, larger than "
                         f"the {MAX_READ_BYTES / 1024**3:.0f} GiB limit")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # swapped since the stat
                raise InputError(f"{path}: the {what} is not a regular file")
            data = fh.read()
    except OSError as e:
        raise InputError(f"{path}: cannot read the {what}: {e.strerror}") from None
    if b"\x00" in data[:65536]:
        raise InputError(f"{path}: the {what} is a binary file (or UTF-16), not UTF-8 text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise InputError(f"{path}:{line}: the {what} is not UTF-8 text "
                         f"(byte 0x{data[e.start]:02x}); save it as UTF-8") from None


def csv_rows(text: str, path, what: str = "file", first_line: int = 1, delimiter: str = ","):
    """An iterator over the CSV rows of `text` (parsed at once); a malformed row (a field over
    the csv module's limit, a bad quote) is a one-line `InputError` naming `path` and line
    (`first_line`: the file's line number of the first line of `text`)."""
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    rows = []
    try:
        for row in reader:
            rows.append(row)
    except csv.Error as e:
        raise InputError(f"{path}:{first_line + reader.line_num - 1}: the {what} is not valid CSV "
                         f"({str(e).split('(')[0].strip()})") from None
    return iter(rows)


def sniff_delimiter(header_line: str) -> str | None:
    """The delimiter of a CSV header line: the most frequent of comma, semicolon and tab, or
    None (white space) when it has none of them."""
    counts = {d: header_line.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=counts.get)
    return best if counts[best] else None


def excerpt(text, limit: int = 40) -> str:
    """`repr` of `text` shortened to about `limit` characters, for error messages."""
    text = str(text)
    return repr(text) if len(text) <= limit else repr(text[:limit]) + "..."


def _check_folder_writable(folder: Path, path) -> None:
    if not folder.exists():
        raise InputError(f"{path}: folder {str(folder)!r} does not exist")
    if not folder.is_dir():
        raise InputError(f"{path}: {str(folder)!r} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{path}: folder {str(folder)!r} is not writable")


def check_destination(path) -> Path:
    """Raise `InputError` now if `path` cannot be written as a regular file.

    **Arguments:**
    - `path`: the file to be written (it may exist: a regular file is replaced).

    **Returns:** `path` as a `Path`.
    """

    path = Path(path)
    if str(path) == "" or path.name in ("", ".", ".."):
        raise InputError(f"{str(path)!r} is not a file name")
    try:
        st = os.stat(path)  # follows a link at the destination: its target's kind counts
    except (FileNotFoundError, NotADirectoryError):  # the folder check below names why
        st = None
    except OSError as e:
        raise InputError(f"{path}: cannot write: {e.strerror}") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise InputError(f"{path} is {_kind(st.st_mode)}, not a regular file; "
                          "refusing to replace it")
    _check_folder_writable(path.parent, path)
    return path


def check_folder(path) -> Path:
    """Raise `InputError` now if `path` cannot be used (or created) as an output folder.

    **Arguments:**
    - `path`: a folder that exists, or whose nearest existing ancestor is a writable folder.

    **Returns:** `path` as a `Path`.
    """

    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise InputError(f"{path} exists and is not a folder")
        _check_folder_writable(path, path)
        return path
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        if ancestor.is_symlink():  # a dangling link: mkdir would fail
            break
        ancestor = ancestor.parent
    _check_folder_writable(ancestor, path)
    return path


def atomic_write(path, write: Callable, *, binary: bool = True, by_name: bool = False) -> None:
    """Write a file atomically and safely (see the module docstring).

    **Arguments:**
    - `path`: the destination file.
    - `write`: called once with an open file object (`binary` or text, UTF-8) to write into;
      with `by_name=True`, with the temporary file's `Path` instead, for libraries that only
      write to a file name (netCDF4). That name was created exclusively; the writer opens
      and truncates it.
    - `binary`: open the temporary file in binary mode (else text, UTF-8, `newline=""`).

    **Returns:** nothing. Raises `InputError` naming `path` if it cannot be written; any error
    of `write` propagates. Either way nothing is left behind.
    """

    path = check_destination(path)
    try:
        old = os.stat(path)
        mode = stat.S_IMODE(old.st_mode)  # a replaced file keeps its permissions
    except FileNotFoundError:
        mode = 0o666 & ~_UMASK
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise InputError(f"{path}: cannot write: {e.strerror or e}") from None
    try:
        text = not binary and not by_name
        fh = os.fdopen(fd, "w" if text else "wb",
                       **({"encoding": "utf-8", "newline": ""} if text else {}))
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise
    try:
        with fh:  # owns the descriptor from here
            os.fchmod(fh.fileno(), mode)
            if by_name:
                created = os.fstat(fh.fileno()).st_ino
                write(Path(tmp))
                st = os.lstat(tmp)
                if st.st_ino != created or not stat.S_ISREG(st.st_mode):
                    raise InputError(f"{path}: the temporary file {tmp!r} was replaced while "
                                      "being written")
            else:
                write(fh)
                fh.flush()
            os.fsync(fh.fileno())
        check_destination(path)  # again: it may have changed during a long write
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)  # removes the name (a link there would go, its target stays)
        except FileNotFoundError:
            pass
        if isinstance(e, OSError):
            raise InputError(f"{path}: cannot write: {e.strerror or e}") from None
        raise
    _sync_folder(path.parent)


def _sync_folder(folder: Path) -> None:
    # make the rename durable; some file systems refuse to fsync a folder, which is harmless
    try:
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def write_text(path, text: str) -> None:
    """Write `text` (UTF-8) to `path` through `atomic_write`."""

    atomic_write(path, lambda fh: fh.write(text), binary=False)


def write_bytes(path, data: bytes) -> None:
    """Write `data` to `path` through `atomic_write`."""

    atomic_write(path, lambda fh: fh.write(data))


def append_text(path, text: str) -> None:
    """Append `text` to `path` (created if missing) by rewriting it through `atomic_write`.

    For the small tables flapjax appends to (`flapjax harmonics --append`): the old content
    and the new rows land in one atomic write, so an interrupted append leaves the old file.
    """

    path = check_destination(path)
    try:
        old = path.read_text(encoding="utf-8") if path.exists() else ""
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}") from None
    if old and not old.endswith("\n"):
        old += "\n"
    write_text(path, old + text)
