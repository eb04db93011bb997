"""Matplotlib figures (non-interactive Agg backend; every function returns the Figure)."""

from __future__ import annotations

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def harmonics_vs_frequency(freq_hz, curves: dict, *, title: str, markers: dict | None = None,
                           styles: dict | None = None):
    """Peak-to-peak strain of harmonics against flapping frequency (style of Figs. 7-8 of
    `000_458aeb0ddcb5d5c1.txt`).

    **Arguments:**

    - `freq_hz`: flapping frequencies [Hz].
    - `curves`: label -> peak-to-peak values [microstrain], same length as `freq_hz`.
    - `title`: figure title.
    - `markers`: optional label -> (x [Hz], y [microstrain]) points drawn as symbols.
    - `styles`: optional label -> matplotlib format string (e.g. "C0--").
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    default = ["-", "--", "-.", ":"]
    for i, (label, values) in enumerate(curves.items()):
        fmt = (styles or {}).get(label, default[i % 4])
        ax.plot(freq_hz, values, fmt, lw=1.8, label=label)
    for label, (x, y) in (markers or {}).items():
        ax.plot(x, y, "D", ms=6, label=label)
    ax.set_xlabel("flapping frequency [Hz]")
    ax.set_ylabel(r"strain magnitude [$\mu\varepsilon$ peak-to-peak]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def wingbeat(phase, series: dict, *, title: str):
    """Strain over one wingbeat (style of Fig. 9 of `000_...txt`).

    **Arguments:** `phase` (fraction of the wingbeat, 0..1), `series` label -> strain
    [microstrain], `title`.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    for label, values in series.items():
        ax.plot(np.append(phase, 1.0), np.append(values, values[0]), lw=1.8, label=label)
    ax.set_xlabel("wingbeat fraction [-]")
    ax.set_ylabel(r"strain [$\mu\varepsilon$]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def save(fig, path) -> None:
    """Write a figure atomically (temporary file, then rename) and close it."""
    import os
    from pathlib import Path

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=120)
    os.replace(tmp, path)
    _plt().close(fig)
