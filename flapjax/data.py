r"""Measured strain records: CSV logger files, ADC counts to strain, resampling.

Conversion chain (derived here; `004_d85614fd45cd03be.txt` ch. 4.2, eqs. 4.5-4.23):

1. counts -> ADC input voltage: $V_{in} = N\,V_{ref}/(2^{b} - 1)$ (eq. 4.6: $N = A_{in}\,1023/5$
   for the 10-bit, 5 V Arduino ADC).
2. ADC voltage -> bridge voltage: $V_G = (V_{in} - V_{offset})/G$ (eqs. 4.5, 4.7: gain
   $G = 1000$, offset 2.5 V).
3. bridge voltage -> strain, with $r = V_G/V_{ex}$ and gauge factor K, $R_G = R(1 + K\varepsilon)$:
   - quarter bridge (eq. 4.8-4.10): $r = \frac{1+K\varepsilon}{2+K\varepsilon} - \frac12
     = \frac{K\varepsilon}{2(2+K\varepsilon)}$, so exactly
     $\varepsilon = \frac{4r}{K(1-2r)}$. (Eq. 4.11 as printed, $\varepsilon = \frac{2r}{K/2 - r}$,
     does not follow from eq. 4.10; the two agree to first order in r and differ by the relative
     amount $2r(1 - 1/K)$, at most 5e-4 on the rig of `004_...txt` where |r| <= 5e-4.)
   - half bridge, two active gauges in adjacent arms with opposite strain (twist,
     $\varepsilon_{top} = -\varepsilon_{bottom}$, eqs. 4.14-4.23): $r = K\varepsilon_{bottom}/2$,
     and the measured difference $\Delta\varepsilon = \varepsilon_{bottom} - \varepsilon_{top}
     = 4r/K$ (eq. 4.23).
   - full bridge, four active arms with strains $\pm\varepsilon$: $r = K\varepsilon$, so
     $\varepsilon = r/K$.

Records whose channel is already strain in microstrain skip the chain (`units="microstrain"`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._io import csv_rows, excerpt, read_text, sniff_delimiter
from .errors import InputError

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
BRIDGES = ("quarter", "half", "full")


@dataclass(frozen=True)
class Bridge:
    """ADC and Wheatstone-bridge settings of one channel (defaults: the rig of `004_...txt`).

    **Arguments:** `bridge` ("quarter", "half", "full"), `gauge_factor` K, `excitation` [V],
    `adc_bits`, `vref` [V], `gain`, `offset` [V] (ADC voltage at zero bridge voltage).
    """

    bridge: str = "quarter"
    gauge_factor: float = 2.0
    excitation: float = 5.0
    adc_bits: int = 10
    vref: float = 5.0
    gain: float = 1000.0
    offset: float = 2.5

    def __post_init__(self):
        if self.bridge not in BRIDGES:
            raise InputError(f"bridge must be one of {', '.join(BRIDGES)}, got {self.bridge!r}")
        for name in ("gauge_factor", "excitation", "vref", "gain"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be positive, got {v!r}")
        if not (isinstance(self.adc_bits, int) and 1 <= self.adc_bits <= 32):
            raise InputError(f"adc_bits must be an integer in 1..32, got {self.adc_bits!r}")

    @property
    def full_scale(self) -> int:
        return 2**self.adc_bits - 1

    def counts_to_strain(self, counts):
        """ADC counts -> strain [-] (for the half bridge: the difference strain)."""
        v_in = np.asarray(counts, dtype=float) * self.vref / self.full_scale
        r = (v_in - self.offset) / self.gain / self.excitation
        K = self.gauge_factor
        if self.bridge == "quarter":
            return 4 * r / (K * (1 - 2 * r))
        if self.bridge == "half":
            return 4 * r / K
        return r / K

    def strain_to_counts(self, strain):
        """Strain [-] -> ADC counts (real-valued, not rounded): the inverse of the chain."""
        e = np.asarray(strain, dtype=float)
        K = self.gauge_factor
        if self.bridge == "quarter":
            r = K * e / (2 * (2 + K * e))
        elif self.bridge == "half":
            r = K * e / 4
        else:
            r = K * e
        v_in = r * self.excitation * self.gain + self.offset
        return v_in * self.full_scale / self.vref


#: largest strain magnitude a record may convert to [-]: 10 % is beyond any foil gauge
#: (rated to 1-5 %); more means the bridge settings are wrong.
MAX_STRAIN = 0.1
#: smallest peak-to-peak strain a record may convert to [-]: 1e-12 is four orders below the
#: resolution of any strain gauge (about 1e-8 with a 24-bit bridge); less means the bridge
#: settings are wrong, and such values underflow the fits (their squares are subnormal).
MIN_STRAIN_PP = 1e-12


@dataclass
class Record:
    """A measured record: time [s] (increasing, possibly irregular) and named channels.

    `units` maps channel -> "counts" or "microstrain"; `notes` lists what the reader found
    (gaps, constant channels).
    """

    t: np.ndarray
    channels: dict
    units: dict
    path: str = ""
    notes: list = field(default_factory=list)

    def channel(self, name: str) -> np.ndarray:
        if name not in self.channels:
            raise InputError(f"unknown channel {name!r} in {self.path or 'record'} "
                              f"(columns: {', '.join(self.channels)})")
        x = self.channels[name]
        if np.ptp(x) == 0:
            raise InputError(f"channel {name!r} is constant ({x[0]:g}): not connected?")
        return x

    def strain(self, name: str, bridge: Bridge | None = None) -> np.ndarray:
        """Channel `name` as strain [-], through `bridge` if it holds ADC counts."""
        x = self.channel(name)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            if self.units.get(name) == "microstrain":
                e = x * 1e-6
            else:
                e = (bridge or Bridge()).counts_to_strain(x)
        big = np.max(np.abs(e)) if np.all(np.isfinite(e)) else math.inf
        if big > MAX_STRAIN:
            raise InputError(
                f"channel {name!r} converts to a strain of {big:.3g} (more than "
                f"{MAX_STRAIN:g}): check the bridge settings (gauge factor, gain, excitation, "
                "vref, offset) or pass --units microstrain")
        if np.ptp(e) < MIN_STRAIN_PP:
            raise InputError(
                f"channel {name!r} converts to a peak-to-peak strain of {np.ptp(e):.3g} (less "
                f"than {MIN_STRAIN_PP:g}): check the bridge settings (gauge factor, gain, "
                "excitation, vref, offset)")
        return e

    def gaps(self, threshold_s: float) -> list[tuple[float, float]]:
        """(start time [s], length [s]) of every sampling interval longer than `threshold_s`."""
        dt = np.diff(self.t)
        idx = np.nonzero(dt > threshold_s)[0]
        return [(float(self.t[i]), float(dt[i])) for i in idx]


#: counter moduli of time stamps that roll over, recognised without `wrap` (2^32: Arduino
#: `micros()` after 71.6 min, `millis()` after 49.7 days; 2^16: 16-bit counters)
WRAP_MODULI = (2**32, 2**16)
#: line prefixes of comment lines, skipped anywhere in a record (logger preambles, notes)
COMMENT_PREFIXES = ("#", "%", "//")
#: delimiters a record may use, by the name the `delimiter` argument takes
DELIMITERS = {",": ",", ";": ";", "tab": "\t", "space": None}
_UNIT_TOKENS = {"us": ("us", "\u00b5s", "usec", "micros", "micro", "microseconds", "microsecond"),
                "ms": ("ms", "msec", "millis", "milli", "milliseconds", "millisecond"),
                "ns": ("ns", "nsec", "nanos", "nano", "nanoseconds", "nanosecond"),
                "s": ("s", "sec", "secs", "second", "seconds")}
_TIME_TOKENS = {"time", "t", "timestamp", "elapsed", "micros", "millis", "nanos", "seconds"}


def _tokens(name: str) -> list[str]:
    return [w for w in re.split(r"[^a-z0-9\u00b5]+", name.lower()) if w]


def time_unit_of(name: str) -> str | None:
    """The time unit a column's name states (`micros`, `t_ms`, `Time (s)`, `time [us]`, a bare
    `time` or `t` in seconds), or None when the name does not say."""
    tokens = _tokens(name)
    for unit, words in _UNIT_TOKENS.items():
        if any(w in words for w in tokens):
            return unit
    return "s" if tokens in (["time"], ["t"]) else None


def _find_time_column(header, path) -> str:
    for h in header:
        if set(_tokens(h)) & _TIME_TOKENS:
            return h
    raise InputError(f"{path}: no time column found (columns: {excerpt(', '.join(header), 120)}):"
                     " pass --time-column")


def read_csv(path, *, time_column: str | None = None, time_unit: str | None = None,
             units: str = "counts", wrap: float | None = None,
             delimiter: str | None = None) -> Record:
    """Read a logger CSV: a header line, a time column and one or more numeric channels.

    **Arguments:**

    - `path`: the file.
    - `time_column`: name of the time column; None or "auto" (default): the first column whose
      name says time (`micros`, `millis`, `time`, `t`, `Time (s)`, `timestamp`, ...).
    - `time_unit`: one of s, ms, us, ns; None or "auto" (default): the unit the column's name
      states (`micros` us, `millis` ms, `time_s`/`Time (s)`/bare `time` or `t` s); a name that
      does not say is an error asking for it.
    - `units`: "counts" (ADC) or "microstrain" for every channel.
    - `wrap`: the counter modulus of the time stamps if known (Arduino `micros()`: $2^{32}$);
      a time stamp that goes backwards is an error unless it is a wrap of this modulus, which
      is then unwrapped and noted. None (default): a step back by $2^{32}$ or $2^{16}$ less
      at most ten typical sampling steps is recognised as such a wrap.
    - `delimiter`: ",", ";", "tab" or "space"; None or "auto" (default): the most frequent of
      comma, semicolon and tab in the header line, else white space.

    The logger dialects this reads: comment lines (`#`, `%`, `//`) anywhere, a byte-order mark,
    CRLF line ends, quoted fields, white space around fields, an empty trailing column (a
    delimiter at the end of each line), decimal commas with a semicolon or tab delimiter, and
    one row of units (`us,counts`) after the header (skipped and noted). Missing values (empty
    fields, `nan`) are left out and noted: a column with none is dropped, then every row with
    one (the record then has a gap there, which the analyses see and report); a missing time
    stamp is an error.
    Rows that cannot be parsed and time stamps that go backwards raise `InputError` naming the
    row (1-based line number in the file). Constant channels are noted.
    """
    path = Path(path)
    time_column = None if time_column == "auto" else time_column
    time_unit = None if time_unit == "auto" else time_unit
    delimiter = None if delimiter == "auto" else delimiter
    if time_unit is not None and time_unit not in TIME_UNITS:
        raise InputError(f"time unit must be one of {', '.join(TIME_UNITS)}, got {time_unit!r}")
    if units not in ("counts", "microstrain"):
        raise InputError(f"units must be counts or microstrain, got {units!r}")
    if delimiter is not None and delimiter not in DELIMITERS:
        raise InputError(f"delimiter must be one of {', '.join(DELIMITERS)} or auto, got "
                         f"{excerpt(delimiter)}")
    text = read_text(path, "record")
    raw_lines = text.splitlines()
    lines = ([("" if ln.lstrip().startswith(COMMENT_PREFIXES) else ln) for ln in raw_lines]
             if re.search(r"^[ \t]*(#|%|//)", text, re.M) else list(raw_lines))
    first = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if first is None:
        raise InputError(f"{path}: empty file")
    sep = sniff_delimiter(lines[first]) if delimiter is None else DELIMITERS[delimiter]
    notes = []
    if first > 0 and all(_is_number(c.strip().strip('"')) for c in lines[first].split(sep)):
        # no header line, but a commented one above the data (numpy.savetxt's "# a,b")
        head = raw_lines[first - 1].lstrip().lstrip("#%/").strip()
        if len(head.split(sep)) == len(lines[first].split(sep)):
            lines[first - 1] = head
            first -= 1
            notes.append(f"the header is the comment on line {first + 1}")
    if sep != ",":  # one dialect for the parser: comma-separated, decimal points
        comma_decimal = sep is not None and "," in "".join(lines[first + 1:first + 50])
        body = "\n".join(lines[first:])
        if comma_decimal:
            head, _, rest = body.partition("\n")
            body = head + "\n" + rest.replace(",", ".")
            notes.append("decimal commas read as decimal points")
        if sep is None:  # runs of white space, none at the ends of a line
            body = re.sub(r"[ \t]+", ",", re.sub(r"^[ \t]+|[ \t]+$", "", body, flags=re.M))
        else:
            body = body.replace(sep, ",")
        lines[first:] = body.split("\n")
    if '"' in text:
        lines = [ln.replace('"', "") for ln in lines]
    header = [h.strip() for h in next(csv_rows(lines[first], path, "record", first + 1), [])]
    if not any(header):
        raise InputError(f"{path}:{first + 1}: the header line names no columns")
    if len(header) > 1 and header[-1] == "":  # a delimiter at the end of every line
        header = header[:-1]
        lines[first + 1:] = [ln.rstrip()[:-1] if ln.rstrip().endswith(",") else ln
                             for ln in lines[first + 1:]]
    if time_column is None:
        time_column = _find_time_column(header, path)
    if time_column not in header:
        raise InputError(f"{path}: no time column {excerpt(time_column)} (columns: "
                          f"{excerpt(', '.join(header), 120)})")
    if time_unit is None:
        time_unit = time_unit_of(time_column)
        if time_unit is None:
            raise InputError(f"{path}: the time column {excerpt(time_column)} does not say its "
                             "unit: pass --time-unit (s, ms, us or ns)")
    units_row = next((i for i in range(first + 1, len(lines)) if lines[i].strip()), None)
    if units_row is not None and not any(_is_number(c) for c in lines[units_row].split(",")):
        notes.append(f"line {units_row + 1} is not numeric (a units row?): skipped")
        lines[units_row] = ""
    data, line_of = _parse_rows(path, lines, first + 1, len(header))
    if len(data) < 2:
        raise InputError(f"{path}: fewer than two data rows")
    ti = header.index(time_column)
    if np.any(np.isinf(data)) or np.any(np.isnan(data[:, ti])):
        row = int(np.nonzero(np.any(np.isinf(data), axis=1) | np.isnan(data[:, ti]))[0][0])
        raise InputError(f"{path}:{int(line_of[row])}: non-finite value")
    missing = np.isnan(data)
    if missing.any():  # missing values (empty fields, nan): columns all missing, then rows
        empty = [k for k in range(len(header)) if missing[:, k].all()]
        if empty:
            notes.append(f"column(s) {', '.join(header[k] for k in empty)} have no values: "
                         "left out")
            keep = [k for k in range(len(header)) if k not in empty]
            header = [header[k] for k in keep]
            data, missing, ti = data[:, keep], missing[:, keep], keep.index(ti)
        rows = missing.any(axis=1)
        if rows.any():
            notes.append(f"{int(rows.sum())} row(s) with missing values left out (the first "
                         f"at line {int(line_of[np.argmax(rows)])}); they read as a gap")
            data, line_of = data[~rows], line_of[~rows]
        if len(data) < 2:
            raise InputError(f"{path}: fewer than two complete data rows")
    raw = data[:, ti]
    steps = np.diff(raw)
    back = np.nonzero(steps <= 0)[0]
    if back.size and wrap is None:  # a counter that rolled over: 2^32 (Arduino micros,
        # millis) or 2^16, where the step plus the modulus is an ordinary sampling step
        i = int(back[0])
        typical = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
        wrap = next((m for m in WRAP_MODULI if 0 < steps[i] + m <= 10 * typical), None)
    if back.size:
        i = int(back[0])
        if wrap is not None and steps[i] < -0.5 * wrap:
            raw = raw + wrap * np.concatenate([[0], np.cumsum(steps < -0.5 * wrap)])
            notes.append(f"time stamps wrapped around {wrap:g} at line {int(line_of[i + 1])}; "
                         "unwrapped")
            back = np.nonzero(np.diff(raw) <= 0)[0]
        if back.size:
            i = int(back[0])
            kind = "wraps around" if steps[i] < -0.5 * np.max(raw) else "goes backwards"
            raise InputError(f"{path}:{int(line_of[i + 1])}: time stamp {data[i + 1, ti]:g} {kind} "
                              f"(previous {data[i, ti]:g})")
    t = (raw - raw[0]) * TIME_UNITS[time_unit]  # from the first stamp: exact for large counts
    channels = {h: data[:, k] for k, h in enumerate(header) if k != ti}
    for name, x in channels.items():
        if np.ptp(x) == 0:
            notes.append(f"channel {name} is constant ({x[0]:g}): not connected?")
    return Record(t=t, channels=channels, units={h: units for h in channels},
                  path=str(path), notes=notes)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _parse_rows(path, lines, start, width):
    """(rows, line): the numeric rows of `lines[start:]` (blank lines skipped) as a float
    array of `width` columns, and each row's 1-based line number in the file.

    Vectorised: one `np.loadtxt` over the whole body (a 1.3 M-row record parses in about a
    second); only when that fails is the body walked row by row, to name the bad line.
    """
    body = [(i + 1, ln) for i, ln in enumerate(lines[start:], start=start) if ln.strip()]
    numbers = [ln for _, ln in body]
    if not numbers:
        raise InputError(f"{path}: fewer than two data rows")
    try:
        data = np.loadtxt(numbers, delimiter=",", ndmin=2, dtype=float, comments=None)
        if data.shape[1] != width and len(numbers):
            raise ValueError
    except ValueError:  # name the bad line; empty fields are missing values (NaN)
        data = np.empty((len(body), width))
        for k, (line, text) in enumerate(body):
            row = next(csv_rows(text, path, "record", line), [])
            if len(row) != width:
                raise InputError(f"{path}:{line}: {len(row)} fields, expected {width}") from None
            try:
                data[k] = [float(c) if c.strip() else math.nan for c in row]
            except ValueError:
                raise InputError(f"{path}:{line}: non-numeric value in {excerpt(text)}") from None
    line = np.fromiter((i for i, _ in body), dtype=np.int64, count=len(body))
    return data.reshape(len(numbers), width), line


def resample(t, x, rate_hz: float, *, max_gap_s: float | None = None):
    """Linear interpolation of (t, x) onto a uniform grid at `rate_hz` [Hz].

    **Returns:** (t_uniform [s], x_uniform, gaps) where `gaps` lists (start [s], length [s]) of
    the sampling intervals longer than `max_gap_s` (default: 5 median intervals): there the
    resampled values are a straight line and should not be trusted.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise InputError(f"resampling rate must be positive, got {rate_hz!r}")
    dt = np.diff(t)
    if max_gap_s is None:
        max_gap_s = 5 * float(np.median(dt))
    idx = np.nonzero(dt > max_gap_s)[0]
    gaps = [(float(t[i]), float(dt[i])) for i in idx]
    n = int(np.floor((t[-1] - t[0]) * rate_hz)) + 1
    tu = t[0] + np.arange(n) / rate_hz
    return tu, np.interp(tu, t, x), gaps
