"""PNG plots of an assessed bag (matplotlib, Agg backend): ``amb assess BAG --plots DIR``.

``time_response.png`` (displacement per axis and coil currents over time),
``orbits.png`` (y over x per bearing and sensor plane), ``spectra.png`` (amplitude spectra
of the displacements), ``sensitivity.png`` (Bode plot of the H1 estimate beside the model,
with the ISO 14839-3 zone limits), the last only for bags with excitation.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from amb_bench.bag import sensitivity


def write_plots(result: dict, folder: str | os.PathLike) -> list[Path]:
    """Write the PNGs for an ``assess(..., keep_curves=True)`` result; returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    series = result["_series"]
    paths = [time_response(series, folder / "time_response.png"),
             orbits(series, folder / "orbits.png"),
             spectra(series, result["sample_time"], folder / "spectra.png")]
    if result.get("sensitivity") and result["sensitivity"]["axes"]:
        paths.append(bode(result["sensitivity"], folder / "sensitivity.png"))
    return paths


def time_response(series: dict, path: Path) -> Path:
    panels = [t for t in ("/amb/displacement_collocated", "/amb/displacement", "/amb/currents")
              if t in series]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 2.6 * len(panels)))
    for ax, topic in zip(np.atleast_1d(axes), panels, strict=True):
        s = series[topic]
        scale, unit = (1.0, "A") if topic == "/amb/currents" else (1e6, "um")
        for j, name in enumerate(s.axes):
            ax.plot(s.stamp, s.values[:, j] * scale, label=name)
        ax.set_ylabel(f"{topic.rsplit('/', 1)[-1]} [{unit}]")
        ax.legend(loc="upper right", fontsize=7, ncol=4)
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    return _save(fig, path)


def orbits(series: dict, path: Path) -> Path:
    planes = []
    for topic in ("/amb/displacement_collocated", "/amb/displacement"):
        if topic in series:
            s = series[topic]
            for x_axis in [a for a in s.axes if a.startswith("x_")]:
                y_axis = "y_" + x_axis[2:]
                if y_axis in s.axes:
                    planes.append((s, x_axis, y_axis))
    fig, axes = plt.subplots(1, max(1, len(planes)), figsize=(3.2 * max(1, len(planes)), 3.4))
    for ax, (s, xa, ya) in zip(np.atleast_1d(axes), planes, strict=False):
        ax.plot(s.values[:, s.axes.index(xa)] * 1e6, s.values[:, s.axes.index(ya)] * 1e6,
                lw=0.8)
        ax.set_title(f"plane {xa[2:]}")
        ax.set_xlabel(f"{xa} [um]")
        ax.set_ylabel(f"{ya} [um]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def spectra(series: dict, sample_time: float, path: Path) -> Path:
    s = series["/amb/displacement"]
    n = len(s.values)
    f = np.fft.rfftfreq(n, sample_time)
    fig, ax = plt.subplots(figsize=(8, 3.4))
    for j, name in enumerate(s.axes):
        amplitude = 2.0 / n * np.abs(np.fft.rfft(np.nan_to_num(s.values[:, j])))
        ax.semilogy(f[1:], np.maximum(amplitude[1:], 1e-15) * 1e6, label=name)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude [um]")
    ax.legend(fontsize=7, ncol=4)
    ax.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def bode(sens: dict, path: Path) -> Path:
    fig, (mag, phase) = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
    for axis, v in sens["axes"].items():
        curve = v.get("curve")
        if curve is None:
            continue
        line = mag.semilogx(curve["f"], sensitivity.db(curve["estimate"]), "o", ms=3,
                            label=f"{axis} H1 estimate")[0]
        mag.semilogx(curve["f"], sensitivity.db(curve["model"]), "-", color=line.get_color(),
                     label=f"{axis} model")
        phase.semilogx(curve["f"], np.degrees(np.angle(curve["estimate"])), "o", ms=3,
                       color=line.get_color())
        phase.semilogx(curve["f"], np.degrees(np.angle(curve["model"])), "-",
                       color=line.get_color())
    for letter, level in zip("ABC", sens["zone_limits_db"], strict=False):
        mag.axhline(level, color="grey", ls="--", lw=0.8)
        mag.text(mag.get_xlim()[0], level, f" {letter}/{chr(ord(letter) + 1)} {level:.1f} dB",
                 va="bottom", fontsize=7, color="grey")
    mag.set_ylabel("|S| [dB]")
    mag.legend(fontsize=7)
    mag.grid(True, which="both", alpha=0.3)
    phase.set_ylabel("phase [deg]")
    phase.set_xlabel("frequency [Hz]")
    phase.grid(True, which="both", alpha=0.3)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
