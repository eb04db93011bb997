"""Reading the small text files a user hands to flapjax (harmonic tables, calibration manifests).

`read_text` never blocks and never dumps a binary file into an error message:

1. `os.stat` first (following links): a folder, FIFO, device or socket is refused by name
   before anything opens it (opening a FIFO for reading blocks until a writer comes);
2. the bytes are read at once; a NUL byte means a binary file, and bytes that are not UTF-8
   are refused with their offset;
3. `excerpt` shortens an offending line or value for an error message.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ._io import _kind
from .errors import InputError

#: the longest excerpt of an offending line or value quoted in an error message.
EXCERPT = 40


def excerpt(text, n: int = EXCERPT) -> str:
    """`repr` of `text` cut to about `n` characters (with `...` where cut)."""
    s = str(text)
    return repr(s) if len(s) <= n else repr(s[:n]) + "..."


def read_text(path, what: str = "file") -> str:
    """The UTF-8 text of the regular file `path`; a one-line `InputError` naming it otherwise.

    **Arguments:** `path`; `what`: how the message names the file (`"data table"`).

    **Returns:** the text (str).
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{what} {str(path)!r} not found") from None
    except OSError as e:
        raise InputError(f"{what} {str(path)!r}: cannot read: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{what} {str(path)!r} is {_kind(st.st_mode)}, not a regular file")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise InputError(f"{what} {str(path)!r}: cannot read: {e.strerror}") from None
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise InputError(f"{what} {str(path)!r} is a binary file (NUL byte at offset {nul}), "
                         "not text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(f"{what} {str(path)!r} is not UTF-8 text (byte 0x{raw[e.start]:02x} "
                         f"at offset {e.start})") from None
