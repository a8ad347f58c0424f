"""Figures and tables of the ``/components/{name}`` topics: what every log holds of every component,
platoon or not (a foreign SSP, one FMU run alone, an ``[[fmu]]`` beside the platoon)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...core.outputs import save_figure
from .logread import RunLog

PREFIX = "/components/"
#: the platoon's own components, drawn by the paper's figures instead
PLATOON = ("reference", "network", "plant_", "controller_", "attitude_")


def component_series(run: RunLog, name: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(t (K,), {output: values (K,) or (K, size)})`` of one component's numeric outputs."""
    msgs = run.messages.get(PREFIX + name, [])
    t = np.array([m["t"] for m in msgs], dtype=float)
    out = {}
    for key in msgs[0] if msgs else {}:
        if key == "t":
            continue
        vals = [m[key] for m in msgs]
        if all(
            isinstance(v, (int, float, bool))
            or (isinstance(v, list) and all(isinstance(x, (int, float, bool)) for x in v))
            for v in vals
        ):
            out[key] = np.array(vals, dtype=float)
    return t, out


def component_names(run: RunLog, foreign_only: bool = False) -> list[str]:
    names = sorted(t[len(PREFIX) :] for t in run.topics if t.startswith(PREFIX))
    return [n for n in names if not (foreign_only and n.startswith(PLATOON))]


def component_figure(plt, run: RunLog, name: str, out: Path, size=(12.0, 7.5), dpi: int = 100) -> Path | None:
    """One figure of a component: each numeric output against time (vectors entry by entry)."""
    t, series = component_series(run, name)
    if not series or t.size == 0:
        return None
    k = len(series)
    cols = 1 if k < 4 else 2
    rows = -(-k // cols)
    fig, axs = plt.subplots(rows, cols, figsize=(size[0], max(2.2 * rows, 3.0)), sharex=True, squeeze=False)
    for ax, (key, v) in zip(axs.flat, series.items()):
        if v.ndim == 1:
            ax.step(t, v, where="post", lw=1.1) if np.all(v == np.round(v)) and v.size > 1 else ax.plot(t, v, lw=1.1)
        else:
            for j in range(v.shape[1]):
                ax.plot(t, v[:, j], lw=1.0, label=f"[{j + 1}]")
            if v.shape[1] <= 8:
                ax.legend(fontsize=7, ncol=min(v.shape[1], 4))
        ax.set_ylabel(key, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axs.flat)[k:]:
        ax.set_visible(False)
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{name}: outputs ({run.path.name})")
    fig.tight_layout()
    path = out / f"component_{name}.png"
    save_figure(fig, path, dpi=dpi)
    plt.close(fig)
    return path


def shared_outputs_table(runs: list[RunLog], labels: list[str]) -> tuple[list[str], list[list[str]]]:
    """``(header, rows)``: every component output the runs share, its final value in each run and the
    largest difference from the first run over their common time points."""
    header = ["output"] + [f"final ({lab})" for lab in labels] + [f"max |diff| to {labels[0]}"]
    rows = []
    common = set(component_names(runs[0]))
    for r in runs[1:]:
        common &= set(component_names(r))
    for name in sorted(common):
        data = [component_series(r, name) for r in runs]
        keys = [k for k in data[0][1] if all(k in d[1] for d in data)]
        for key in keys:
            finals, diffs = [], []
            t0, v0 = data[0][0], data[0][1][key]
            for t, s in data:
                v = s[key]
                finals.append(np.array2string(v[-1], precision=6) if v.ndim > 1 else f"{v[-1]:.6g}")
                _, i0, i1 = np.intersect1d(np.round(t0, 9), np.round(t, 9), return_indices=True)
                if i0.size and v0.shape[1:] == v.shape[1:]:
                    diffs.append(float(np.max(np.abs(v0[i0] - v[i1]))))
            rows.append([f"{name}.{key}"] + finals + [f"{max(diffs[1:], default=0.0):.3g}"])
    return header, rows
