"""Plots (matplotlib, Agg).  Results' ``.plot()`` methods delegate here.

Every axis label carries its unit.  Functions return the Axes they drew on.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np


def _axes(ax=None, figsize=(7, 4.5)):
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    return ax


def save_figure(fig, path, dpi: int = 120) -> None:
    """Write a figure atomically (temporary file, then rename) and close it."""
    import matplotlib.pyplot as plt
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=directory)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        plt.close(fig)


def plot_campbell(cb, ax=None, *, title: str | None = None, orders=(1.0,)):
    """Campbell diagram: tracked natural frequencies and the synchronous line(s)."""
    ax = _axes(ax, figsize=(8.5, 4.5))
    s = cb.speeds_hz
    styles = {"forward": "-", "backward": "--", "mixed": ":"}
    for j in range(cb.frequency_hz.shape[1]):
        w = cb.whirl[len(s) // 2, j]
        ax.plot(s, cb.frequency_hz[:, j], styles.get(w, "-"), lw=1.4,
                label=f"mode {j + 1} ({w})")
    for o in orders:
        ax.plot(s, o * s, "k-", lw=1.0, alpha=0.7, label=f"{o:g}X")
    for c in cb.critical_speeds():
        ax.plot(c["speed_hz"], c["speed_hz"], "ro", ms=5)
        ax.annotate(f"{c['speed_hz']:.1f} Hz", (c["speed_hz"], c["speed_hz"]),
                    textcoords="offset points", xytext=(6, -12), fontsize=8)
    top = max(float(np.nanmax(cb.frequency_hz[:, :min(6, cb.frequency_hz.shape[1])])),
              float(s.max())) * 1.05
    ax.set_ylim(0, top)
    ax.set_xlim(s.min(), s.max())
    ax.set_xlabel("rotor speed (Hz)")
    ax.set_ylabel("natural frequency (Hz)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    if title:
        ax.set_title(title)
    return ax
