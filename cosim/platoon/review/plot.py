"""Plots of a run from its MCAP log (the same topics Foxglove shows), with matplotlib.

``cosim plot LOG.mcap -o FIG.png``: the spacing errors of every UAV inside their enforced funnels
(x, y, z), the neighbour distances against the safety distance and range, and ``Gamma(t)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...core.outputs import save_figure
from ...errors import CosimError
from ..errors import LogError
from .logread import read_log


def plot_run(log: str | Path, out: str | Path) -> Path:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise CosimError("cosim plot needs matplotlib: pip install '.[plot]'") from None
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    fmt = Path(out).suffix.lower().lstrip(".")
    if fmt not in formats:  # before the log is read: nothing drawn for a file that cannot be written
        raise CosimError(
            f"-o {out}: {'no image format (no suffix)' if not fmt else f'unknown image format {fmt!r}'}; "
            f"give one of {', '.join(sorted(formats))}"
        )
    run = read_log(log)
    msgs, metrics = run.messages, run.metrics
    n = sum(1 for t in msgs if t.endswith("/error"))
    if n == 0:
        return _plot_components(plt, run, Path(out))
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    colors = plt.cm.viridis(np.linspace(0, 0.9, n))
    for ax, j, label in ((axes[0, 0], 0, "x"), (axes[0, 1], 1, "y"), (axes[1, 0], 2, "z")):
        for i in range(1, n + 1):
            e = msgs[f"/uav{i}/error"]
            t = np.array([m["t"] for m in e])
            ax.plot(t, [m["delta"][j] for m in e], color=colors[i - 1], lw=1.2, label=f"UAV {i}")
            if i == 1:
                ax.plot(t, [m["upper"][j] for m in e], "k--", lw=0.8, label="funnel")
                ax.plot(t, [m["lower"][j] for m in e], "k--", lw=0.8)
        ax.set_ylabel(f"delta_{label} [m]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=2)
    ax = axes[1, 1]
    links = msgs.get("/platoon/links", [])
    if links:
        t = np.array([m["t"] for m in links])
        d = np.array([m["distance"] for m in links])
        for i in range(1, n):
            ax.plot(t, d[:, i], color=colors[i], lw=1.2, label=f"{i}-{i + 1}")
    gamma = [m["gamma"] for m in msgs["/uav1/control"]]
    ax2 = ax.twinx()
    ax2.plot([m["t"] for m in msgs["/uav1/control"]], gamma, color="tab:red", lw=0.8, alpha=0.6)
    ax2.set_ylabel("Gamma(t)", color="tab:red")
    ax.set_ylabel("neighbour distance [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    for a in axes[1]:
        a.set_xlabel("t [s]")
    title = f"{metrics.get('scenario', '')} / {metrics.get('preset', '')}: |delta|(T) = "
    dT = (metrics.get("platoon") or {}).get("delta_norm_at_T")
    fig.suptitle(title + (f"{dT:.2e}" if dT is not None else "-"), fontsize=10)
    fig.tight_layout()
    out = Path(out)
    save_figure(fig, out, dpi=90)
    plt.close(fig)
    return out


def _plot_components(plt, run, out: Path) -> Path:
    """A log without platoon topics: every component's numeric outputs against time, one row each."""
    from .component_figures import component_names, component_series

    rows = [(c, k, v, t) for c in component_names(run) for t, s in [component_series(run, c)] for k, v in s.items()]
    if not rows:
        raise LogError(f"{run.path}: no platoon topics and no /components topics: nothing to plot")
    shown = rows[:16]
    fig, axs = plt.subplots(len(shown), 1, figsize=(10, max(1.8 * len(shown), 3.0)), sharex=True, squeeze=False)
    for ax, (c, k, v, t) in zip(axs[:, 0], shown):
        ax.plot(t, v, lw=1.1)
        ax.set_ylabel(f"{c}.{k}", fontsize=8)
        ax.grid(alpha=0.3)
    axs[-1, 0].set_xlabel("t [s]")
    more = f" (first 16 of {len(rows)} outputs; cosim report draws them all)" if len(rows) > 16 else ""
    fig.suptitle(f"{run.path.name}: component outputs{more}")
    fig.tight_layout()
    save_figure(fig, out, dpi=100)
    plt.close(fig)
    return out
