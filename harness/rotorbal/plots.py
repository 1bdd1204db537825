"""Plots (matplotlib, Agg).  Results' ``.plot()`` methods delegate here.

Every axis label carries its unit.  Functions return the Axes they drew on.
"""

from __future__ import annotations


import numpy as np

from rotorbal.atomic import atomic_path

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
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=dpi)
    finally:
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


# ----------------------------------------------------------------------------- run-ups (issue 5)
def _fig(nrows=1, ncols=1, figsize=(8, 5), **kw):
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt.subplots(nrows, ncols, figsize=figsize, constrained_layout=True, **kw)


def plot_time_series(run, ax=None, *, channels=None, title: str | None = None):
    """Probe displacement against time (um), with the speed (Hz) on a second axis."""
    ax = _axes(ax, figsize=(9, 4.5))
    chans = list(channels or [c for c, loc in run.locations.items() if loc[1] == "x"])
    for c in chans:
        ax.plot(run.time_s, run.probes[c] / 1e-6, lw=0.5, label=c)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("displacement (um)")
    ax.grid(True, alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(run.time_s, run.speed_hz, "k--", lw=1.0, label="speed")
    ax2.set_ylabel("speed (Hz)")
    ax.legend(fontsize=7, ncol=4, loc="upper left")
    if title:
        ax.set_title(title)
    return ax


def plot_bode(tables, probes=None, *, labels=None, title: str | None = None, path=None):
    """Bode plot: 1X amplitude (um 0-peak) and phase lag (deg) against speed (Hz).

    Parameters
    ----------
    tables : PhasorTable or sequence of PhasorTable
        Overlaid (e.g. before and after).
    probes : sequence of str, optional
        Probes to show (default all of the first table's x probes, or all).
    labels : sequence of str, optional
        Legend label per table.
    path : path, optional
        Save the figure there (and close it).
    """
    tables, labels, probes = _tables_labels_probes(tables, labels, probes)
    fig, (a1, a2) = _fig(2, 1, figsize=(9, 7), sharex=True)
    for style, color, label, speed, amp, phase in _curves(tables, labels, probes):
        a1.plot(speed, amp / 1e-6, style, color=color, lw=1.0, label=label)
        a2.plot(*_break_wraps(speed, phase), style, color=color, lw=0.8)
    a1.set_ylabel("1X amplitude (um 0-peak)")
    a2.set_ylabel("phase lag (deg)")
    a2.set_ylim(0, 360)
    a2.set_yticks(range(0, 361, 90))
    a2.set_xlabel("rotor speed (Hz)")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    a1.legend(fontsize=7, ncol=len(tables), loc="upper left")
    if title:
        a1.set_title(title)
    if path is not None:
        save_figure(fig, path)
    return a1


def _tables_labels_probes(tables, labels, probes):
    """Phasor tables as a list, a label per table, and the probes to show (default: the
    first table's x probes, or all of them)."""
    tables = list(tables) if isinstance(tables, (list, tuple)) else [tables]
    labels = list(labels or ([""] if len(tables) == 1 else
                             [f"run {i + 1}" for i in range(len(tables))]))
    if probes is None:
        first = tables[0]
        xs = [p for p, loc in zip(first.probes, first.locations) if loc and loc[1] == "x"]
        probes = xs or list(first.probes)
    return tables, labels, probes


def _curves(tables, labels, probes):
    """Per table and probe, sorted by speed: (line style, colour, legend label, speed (Hz),
    amplitude (m), phase lag (deg)); style follows the table, colour the probe."""
    styles = ["-", "--", ":", "-."]
    for ti, (tab, lab) in enumerate(zip(tables, labels)):
        order = np.argsort(tab.speed_hz, kind="stable")
        for pi, p in enumerate(probes):
            if p not in tab.probes:
                continue
            i = tab.index(p)
            yield (styles[ti % 4], f"C{pi % 10}", f"{p} {lab}".strip(), tab.speed_hz[order],
                   tab.amplitude[i][order], tab.phase_deg[i][order])


def _break_wraps(x, phase_deg):
    """Insert NaN where a 0..360 phase wraps, so the line is not drawn across the plot."""
    x = np.asarray(x, float)
    y = np.asarray(phase_deg, float)
    cut = np.flatnonzero(np.abs(np.diff(y)) > 180.0) + 1
    return np.insert(x, cut, np.nan), np.insert(y, cut, np.nan)


def plot_polar(tables, probes=None, *, labels=None, title: str | None = None, path=None):
    """Polar (Nyquist) plot of the 1X phasors: radius um 0-peak, angle = phase lag (deg),
    drawn clockwise from the top like a vibration analyser's polar plot."""
    tables, labels, probes = _tables_labels_probes(tables, labels, probes)
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(7.5, 7), constrained_layout=True)
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    for style, color, label, _, amp, phase in _curves(tables, labels, probes):
        ax.plot(np.deg2rad(phase), amp / 1e-6, style, color=color, lw=0.9, label=label)
    head = (title + "\n") if title else ""
    ax.set_title(head + "1X polar: radius um 0-peak, angle = phase lag (deg)", fontsize=9)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.1, -0.12), ncol=len(tables))
    if path is not None:
        save_figure(fig, path)
    return ax


def plot_eccentricity(length, curves, *, path=None, title: str | None = None):
    """Eccentricity curves X(z) and Y(z) (um) along the shaft (the paper's Figs 7-8).

    Parameters
    ----------
    length : float
        Shaft length (m).
    curves : sequence of (label, x_coeffs, y_coeffs, style)
        Ascending coefficients (m per m^i).
    """
    from rotorfe.eccentricity import evaluate
    z = np.linspace(0.0, length, 200)
    fig, (a1, a2) = _fig(1, 2, figsize=(11, 4.5))
    for label, cx, cy, style in curves:
        a1.plot(z, evaluate(np.asarray(cx, float), z) / 1e-6, style, label=label)
        a2.plot(z, evaluate(np.asarray(cy, float), z) / 1e-6, style, label=label)
    for a, name in ((a1, "X(z)"), (a2, "Y(z)")):
        a.set_xlabel("axial position z from node 1 (m)")
        a.set_ylabel(f"eccentricity {name} (um)")
        a.grid(True, alpha=0.3)
        a.axhline(0, color="k", lw=0.5)
        a.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return a1


def plot_runup_response(runs, node, *, labels=None, limit=None, path=None,
                        title: str | None = None):
    """Run-up response at a node: the x-probe signal against speed (um), before/after overlaid
    (the paper's Figs 9-10 and 13-14), with the allowable amplitude."""
    fig, ax = _fig(figsize=(9, 4.8))
    labels = list(labels or [f"run {i + 1}" for i in range(len(runs))])
    for i, (run, lab) in enumerate(zip(runs, labels)):
        ax.plot(run.speed_hz, run.probe(node, "x") / 1e-6, lw=0.4, color=f"C{i}", alpha=0.8,
                label=f"node {node} x, {lab}")
    if limit is not None:
        ax.axhline(limit / 1e-6, color="r", ls="--", lw=1.0, label=f"limit {limit / 1e-6:.0f} um")
        ax.axhline(-limit / 1e-6, color="r", ls="--", lw=1.0)
    ax.set_xlabel("rotor speed (Hz)")
    ax.set_ylabel(f"displacement at node {node} (um)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    if title:
        ax.set_title(title)
    if path is not None:
        save_figure(fig, path)
    return ax


def plot_orbits(runs, node, speeds_hz, *, labels=None, path=None, title: str | None = None):
    """Orbits (x against y, um) at a node over one revolution at chosen speeds."""
    fig, axes = _fig(1, len(speeds_hz), figsize=(3.6 * len(speeds_hz), 3.9), squeeze=False)
    labels = list(labels or [f"run {i + 1}" for i in range(len(runs))])
    for k, s in enumerate(speeds_hz):
        ax = axes[0, k]
        for i, (run, lab) in enumerate(zip(runs, labels)):
            near = np.flatnonzero(np.abs(run.speed_hz - s) <= max(0.5, 0.005 * s))
            j = int(near[near.size // 2]) if near.size else int(np.argmin(np.abs(run.speed_hz - s)))
            n = max(int(round(1.0 / max(s, 1e-9) / (run.time_s[1] - run.time_s[0]))), 2)
            lo = int(np.clip(j - n // 2, 0, max(run.time_s.size - n - 1, 0)))
            hi = min(lo + n + 1, run.time_s.size)
            ax.plot(run.probe(node, "x")[lo:hi] / 1e-6, run.probe(node, "y")[lo:hi] / 1e-6,
                    color=f"C{i}", lw=1.0, label=lab)
            ax.plot(run.probe(node, "x")[lo] / 1e-6, run.probe(node, "y")[lo] / 1e-6, "o",
                    color=f"C{i}", ms=3)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"node {node}, {s:g} Hz", fontsize=9)
        ax.set_xlabel("x (um)")
        ax.set_ylabel("y (um)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return axes[0, 0]


def plot_sweep_effect(result, *, path=None):
    """Orbit amplitude at the control node near the critical: the steady-state harmonic
    prediction of the identified rotor against uncorrected run-ups at several rates."""
    fig, ax = _fig(figsize=(9, 5))
    node = result.control_node
    pred = result.steady
    lo = min(c.speed_hz.min() for c in result.sweeps)
    if pred is not None:
        j = pred.column(node)
        sel = pred.speeds_hz >= lo
        ax.plot(pred.speeds_hz[sel], pred.amplitude[sel, j] / 1e-6, "k-", lw=2.0, alpha=0.6,
                label="steady state (harmonic, identified rotor)")
    for i, c in enumerate(result.sweeps):
        ax.plot(c.speed_hz, c.amplitude / 1e-6, "-", color=f"C{i}", lw=1.0,
                label=f"FMU run-up {c.rate_hz_per_s:g} Hz/s (peak {c.peak / 1e-6:.0f} um at "
                      f"{c.peak_speed_hz:.1f} Hz)")
    ax.set_xlim(lo, max(c.speed_hz.max() for c in result.sweeps))
    ax.set_xlabel("rotor speed (Hz)")
    ax.set_ylabel(f"1X orbit semi-major axis at node {node} (um)")
    ax.set_title("sweep-rate effect near the first bending critical (uncorrected)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    if path is not None:
        save_figure(fig, path)
    return ax


def balance_plots(result, out_dir) -> dict:
    """Every PNG of a balancing report (:mod:`rotorbal.report`); returns ``{title: path}``."""
    import os
    out = os.fspath(out_dir)
    b, a = result.before, result.after
    labels = ["before", "after"]
    written = {}

    def p(name):
        return os.path.join(out, name)

    plot_bode([b.sweep_table, a.sweep_table], labels=labels,
              title=f"{result.model}: 1X Bode per probe (x), before and after", path=p("bode.png"))
    written["Bode"] = p("bode.png")
    sel_b = _sweep_only(b.sweep_table, result.profile.dwells[1][2])
    sel_a = _sweep_only(a.sweep_table, result.profile.dwells[1][2])
    plot_polar([sel_b, sel_a], labels=labels, title=f"{result.model}: run-up polar",
               path=p("polar.png"))
    written["Polar"] = p("polar.png")
    plot_eccentricity(result.id_subtract.length, [
        ("planted" if result.demo else "as run (start values)",
         [result.planted.get(f"ecc_x_{i}", 0.0) for i in range(6)],
         [result.planted.get(f"ecc_y_{i}", 0.0) for i in range(6)], "k:"),
        ("identified before (subtract)", result.id_subtract.x_coeffs,
         result.id_subtract.y_coeffs, "C0-"),
        ("identified before (joint)", result.id_joint.x_coeffs, result.id_joint.y_coeffs, "C2--"),
        ("identified after (subtract)", a.identification.x_coeffs, a.identification.y_coeffs,
         "C1-"),
        ("identified after (joint)", a.identification_joint.x_coeffs,
         a.identification_joint.y_coeffs, "C3--"),
    ], title="eccentricity before and after balancing (cf. paper Figs 7-8)",
        path=p("eccentricity.png"))
    written["Eccentricity X(z), Y(z)"] = p("eccentricity.png")
    limit = next((lim.allowable for lim in result.limits if lim.condition == "first_critical"),
                 None)
    nodes = sorted({result.control_node, *(lim.node for lim in result.limits)})
    for node in nodes:
        name = f"runup_node{node}.png"
        plot_runup_response([b.run, a.run], node, labels=labels,
                            limit=limit if node == result.control_node else None,
                            title=f"run-up response at node {node} (cf. paper Figs 9-10, 13-14)",
                            path=p(name))
        written[f"Run-up response node {node}"] = p(name)
    speeds = [result.settings.slow_roll_hz, result.settings.measurement_hz,
              round(b.peak_speed_hz, 1), result.settings.operating_hz]
    plot_orbits([b.run, a.run], result.control_node, speeds, labels=labels,
                path=p("orbits.png"), title=f"orbits at node {result.control_node}")
    written["Orbits"] = p("orbits.png")
    plot_sweep_effect(result, path=p("sweep_effect.png"))
    written["Sweep-rate effect"] = p("sweep_effect.png")
    fig, ax = _fig(figsize=(9, 5.5))
    plot_campbell(result.campbell, ax=ax, title=f"{result.model}: Campbell diagram with 1X")
    save_figure(fig, p("campbell.png"))
    written["Campbell"] = p("campbell.png")
    return written


def _sweep_only(table, t0):
    import dataclasses
    sel = table.time_s >= t0
    return dataclasses.replace(table, speed_hz=table.speed_hz[sel], time_s=table.time_s[sel],
                               phasors=table.phasors[:, sel], revs=table.revs[sel],
                               residual_rms=table.residual_rms[:, sel])
