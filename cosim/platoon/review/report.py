"""The paper's figures from a log alone, and runs side by side.

``cosim report LOG.mcap -o DIR``: PNG figures (position and attitude errors in their funnels,
control inputs, ``tau_hat`` against the true disturbance, ``|W_hat|`` and ``Gamma(t)`` with ``T``,
neighbour distances against the safety distance and the range, the platoon's 3D and top-view
paths) and ``index.html`` holding them and the metrics table. A log without some topics gets the
figures it can and the page says what is missing.

``cosim compare LOG... -o DIR``: the same quantities overlaid per run, and the paper-style table
(one column per run) as Markdown and CSV.
"""

from __future__ import annotations

import base64
import csv
import html
import io
from pathlib import Path

import numpy as np

from ...core.outputs import save_figure, write_atomic
from ...errors import CosimError
from ...vehicle.eta import AXES
from . import markdown
from .component_figures import component_figure, component_names, shared_outputs_table
from .logread import RunLog, read_log

DPI = 100
SIZE = (12.0, 7.5)  # inches: 1200 x 750 pixels at DPI


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise CosimError("cosim report/compare need matplotlib: pip install '.[plot]'") from None
    plt.rcParams.update({"font.size": 10, "axes.titlesize": 11, "axes.grid": True, "grid.alpha": 0.3})
    return plt


def _colors(plt, n: int):
    return plt.cm.viridis(np.linspace(0, 0.9, max(n, 1)))


def _mark_T(ax, T: float | None) -> None:
    if T is not None:
        ax.axvline(T, color="tab:red", lw=1.0, ls=":", label=f"T = {T:g} s")


def _save(fig, out: Path, name: str) -> Path:
    path = out / name
    save_figure(fig, path, dpi=DPI)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _T(run: RunLog) -> float | None:
    T = (run.metrics.get("platoon") or {}).get("T")
    if T is None:
        T = run.scenario_value("controller", "T")
    return float(T) if T is not None else None


# --- one run -----------------------------------------------------------------------------------------
def _errors_figure(plt, run: RunLog, out: Path, axes: range, name: str, title: str) -> Path | None:
    d = run.series("error", "delta")
    lo, hi = run.series("error", "lower"), run.series("error", "upper")
    if d is None or lo is None or hi is None:
        return None
    t, delta = d
    fig, axs = plt.subplots(len(axes), 1, figsize=SIZE, sharex=True)
    colors = _colors(plt, run.n)
    for ax, j in zip(axs, axes):
        ax.fill_between(t, lo[1][0, :, j], hi[1][0, :, j], color="0.85", label="enforced funnel")
        for i in range(run.n):
            ax.plot(t, delta[i, :, j], color=colors[i], lw=1.2, label=f"UAV {i + 1}")
        _mark_T(ax, _T(run))
        ax.set_ylabel(f"delta_{AXES[j]} [{'m' if j < 3 else 'rad'}]")
    axs[0].legend(fontsize=8, ncol=min(run.n + 2, 8), loc="upper right")
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, out, name)


def _six(plt, title: str, ylabel: list[str]):
    fig, axs = plt.subplots(2, 3, figsize=SIZE, sharex=True)
    for ax, j in zip(axs.flat, range(6)):
        ax.set_title(AXES[j])
        ax.set_ylabel(ylabel[j])
    for ax in axs[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(title)
    return fig, axs


def _control_figure(plt, run: RunLog, out: Path) -> Path | None:
    s = run.series("control", "tau")
    if s is None:
        return None
    t, tau = s
    fig, axs = _six(plt, "Control inputs tau (generalized force)", ["N"] * 3 + ["N m"] * 3)
    colors = _colors(plt, run.n)
    for ax, j in zip(axs.flat, range(6)):
        for i in range(run.n):
            ax.plot(t, tau[i, :, j], color=colors[i], lw=1.0, label=f"UAV {i + 1}")
        _mark_T(ax, _T(run))
    axs[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, out, "control_inputs.png")


def _disturbance_figure(plt, run: RunLog, out: Path) -> Path | None:
    s = run.series("control", "tau_hat")
    if s is None:
        return None
    t, tau_hat = s
    true = run.series("state", "tau_dist")
    fig, axs = _six(plt, "Disturbance estimate tau_hat against the true disturbance tau_dist", ["N"] * 3 + ["N m"] * 3)
    colors = _colors(plt, run.n)
    for ax, j in zip(axs.flat, range(6)):
        if true is not None:
            ax.plot(true[0], true[1][0, :, j], "k--", lw=1.0, label="true tau_dist")
        for i in range(run.n):
            ax.plot(t, tau_hat[i, :, j], color=colors[i], lw=1.0, alpha=0.8, label=f"tau_hat UAV {i + 1}")
    axs[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, out, "disturbance.png")


def _adaptation_figure(plt, run: RunLog, out: Path) -> Path | None:
    w, g = run.series("control", "w_hat_norm"), run.series("control", "gamma")
    if w is None or g is None:
        return None
    fig, (a, b) = plt.subplots(2, 1, figsize=SIZE, sharex=True)  # separate axes: |W_hat| ~ 1, Gamma ~ 100
    colors = _colors(plt, run.n)
    for i in range(run.n):
        a.plot(w[0], w[1][i], color=colors[i], lw=1.0, label=f"UAV {i + 1}")
    a.set_ylabel("|W_hat| (Frobenius)")
    a.legend(fontsize=8)
    b.plot(g[0], g[1][0], color="tab:red", lw=1.2, label="Gamma(t) (every UAV)")
    _mark_T(b, _T(run))
    b.set_ylabel("Gamma(t)")
    b.set_xlabel("t [s]")
    b.legend(fontsize=8)
    fig.suptitle("RBF weights and the gain schedule")
    fig.tight_layout()
    return _save(fig, out, "adaptation.png")


def _distance_figure(plt, run: RunLog, out: Path) -> Path | None:
    links = run.links()
    if links is None or run.n < 2:
        return None
    t, d = links
    fig, ax = plt.subplots(figsize=SIZE)
    colors = _colors(plt, run.n)
    for i in range(1, run.n):
        ax.plot(t, d[:, i], color=colors[i], lw=1.2, label=f"UAV {i} - UAV {i + 1}")
    ka, kc = run.scenario_value("network", "safety_distance"), run.scenario_value("network", "range")
    if ka is not None:
        ax.axhline(ka, color="tab:red", ls="--", lw=1.0, label=f"safety distance kappa_a = {ka:g} m")
    if kc is not None:
        ax.axhline(kc, color="tab:orange", ls="--", lw=1.0, label=f"range kappa_c = {kc:g} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("neighbour distance [m]")
    ax.set_yscale("log")  # distances are positive; both limits stay readable
    ax.legend(fontsize=8)
    ax.set_title("Neighbour distances against the safety distance and the communication range")
    fig.tight_layout()
    return _save(fig, out, "distances.png")


def _paths_figure(plt, run: RunLog, out: Path) -> Path | None:
    s = run.series("state", "eta")
    if s is None:
        return None
    _, eta = s
    fig = plt.figure(figsize=SIZE)
    a3 = fig.add_subplot(1, 2, 1, projection="3d")
    top = fig.add_subplot(1, 2, 2)
    colors = _colors(plt, run.n)
    for i in range(run.n):
        x, y, z = eta[i, :, 0], eta[i, :, 1], eta[i, :, 2]
        a3.plot(x, y, z, color=colors[i], lw=1.2, label=f"UAV {i + 1}")
        a3.scatter([x[0]], [y[0]], [z[0]], color=colors[i], marker="o", s=15)
        top.plot(x, y, color=colors[i], lw=1.2, label=f"UAV {i + 1}")
        top.plot(x[0], y[0], "o", color=colors[i], ms=4)
        top.plot(x[-1], y[-1], "s", color=colors[i], ms=5)
    a3.set_xlabel("x [m]")
    a3.set_ylabel("y [m]")
    a3.set_zlabel("z [m]")
    a3.set_title("3D paths (o: start)")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("top view (o: start, square: end)")
    top.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, out, "paths.png")


FIGURES = (
    ("position_errors.png", "position errors delta_x, delta_y, delta_z in their funnels"),
    ("attitude_errors.png", "attitude errors delta_phi, delta_theta, delta_psi in their funnels"),
    ("control_inputs.png", "control inputs tau"),
    ("disturbance.png", "tau_hat against the true disturbance"),
    ("adaptation.png", "|W_hat| and Gamma(t) with T"),
    ("distances.png", "neighbour distances against kappa_a and kappa_c"),
    ("paths.png", "3D and top-view paths"),
)


def _cascade_figure(plt, run: RunLog, out: Path) -> Path | None:
    """The attitude loops of a cascade run (docs/control-law.md §9): desired against actual roll and
    pitch, the attitude error Psi, each plant's thrust margin and its saturated steps."""
    loops = [i for i in range(1, run.n + 1) if f"/components/attitude_{i}" in run.topics]
    if not loops:
        return None
    from .component_figures import component_series

    fig, axs = plt.subplots(2, 2, figsize=SIZE, sharex=True)
    colors = _colors(plt, run.n)
    for i in loops:
        t_a, a = component_series(run, f"attitude_{i}")
        t_p, p = component_series(run, f"plant_{i}")
        c = colors[i - 1]
        if "attitude_d" in a and "eta" in p:
            axs[0, 0].plot(t_a, a["attitude_d"][:, 0], color=c, lw=0.8, ls="--")
            axs[0, 0].plot(t_p, p["eta"][:, 3], color=c, lw=1.0, label=f"UAV {i}")
            axs[0, 1].plot(t_a, a["attitude_d"][:, 1], color=c, lw=0.8, ls="--")
            axs[0, 1].plot(t_p, p["eta"][:, 4], color=c, lw=1.0)
        if "attitude_error" in a:
            axs[1, 0].semilogy(t_a, np.maximum(a["attitude_error"], 1e-12), color=c, lw=1.0)
        if "thrust_margin" in p:
            axs[1, 1].plot(t_p, p["thrust_margin"], color=c, lw=1.0)
            if "saturated" in p:
                sat = p["saturated"] > 0.5
                axs[1, 1].plot(t_p[sat], np.zeros(int(sat.sum())), "x", color=c, ms=4)
    axs[0, 0].set(ylabel="roll phi [rad] (dashed: desired)")
    axs[0, 1].set(ylabel="pitch theta [rad] (dashed: desired)")
    axs[1, 0].set(ylabel="attitude error Psi", xlabel="t [s]")
    axs[1, 1].set(ylabel="thrust margin (x: saturated)", xlabel="t [s]", ylim=(-0.05, 1.05))
    axs[0, 0].legend(fontsize=8)
    for ax in axs.flat:
        _mark_T(ax, _T(run))
    fig.suptitle("The cascade's attitude loops: the law sets position and yaw, the loops roll and pitch")
    fig.tight_layout()
    return _save(fig, out, "cascade.png")


def _fmt(x, spec: str = "{:.3g}") -> str:
    return "-" if x is None else spec.format(x)


def metrics_rows(m: dict) -> list[tuple[str, str]]:
    """The paper-style metrics of one run, as (name, formatted value)."""
    p = m.get("platoon") or {}
    return [
        ("status", str(m.get("status", "-"))),
        ("|delta| at T", _fmt(p.get("delta_norm_at_T"), "{:.3e}")),
        ("|delta| at the end", _fmt(p.get("delta_norm_end"), "{:.3e}")),
        ("convergence time [s]", _fmt(p.get("converged_after_s"), "{:.3f}")),
        ("max funnel ratio", _fmt(p.get("max_funnel_ratio"), "{:.3f}")),
        ("max |tau - G| [N]", _fmt(p.get("max_abs_tau_minus_G"), "{:.2f}")),
        ("min neighbour distance [m]", _fmt(p.get("min_neighbour_distance"), "{:.3f}")),
        ("funnel breaches", _fmt(p.get("breach_events"), "{:d}")),
    ] + (
        [  # the cascade (docs/control-law.md §9): funnels on x, y, z, psi; the attitude loops' own figures
            ("attitude loops (cascade)", _fmt(p.get("attitude_loops"), "{:d}")),
            ("rotors saturated [s, all UAVs]", _fmt(p.get("saturated_time_s"), "{:.3f}")),
            ("min thrust margin", _fmt(p.get("min_thrust_margin"), "{:.3f}")),
            (
                "max attitude error Psi",
                _fmt(max((u.get("max_attitude_error") or 0.0 for u in m.get("per_uav", [])), default=None), "{:.2e}"),
            ),
        ]
        if p.get("attitude_loops")
        else []
    )


def replaced_notes(m: dict) -> list[str]:
    """One sentence per component an FMU replaced: what it does not publish, what the monitor derived."""
    out = []
    for name, r in sorted((m.get("replaced") or {}).items()):
        line = f"{name} is {r.get('fmu')} ([[fmu]] {r.get('entry')})"
        if r.get("missing"):
            line += f"; it does not publish {', '.join(r['missing'])} (left out of its messages and figures)"
        if r.get("derived"):
            line += f"; {', '.join(r['derived'])} computed by the monitor from the plants' states" + (
                " against the scenario's funnel" if r.get("kind") == "controller" else ""
            )
        if r.get("dropped_inputs"):
            line += f"; it does not read {', '.join(r['dropped_inputs'])}"
        out.append(line)
    return out


def _img(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def report(log: str | Path, out_dir: str | Path) -> tuple[list[Path], list[str]]:
    """Figures and ``index.html`` of one run into ``out_dir``: ``(written files, missing topics)``."""
    run = read_log(log)
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    made = {
        "position_errors.png": _errors_figure(
            plt,
            run,
            out,
            range(0, 3),
            "position_errors.png",
            "Position errors in their enforced funnels (-H lambda1 rho, lambda1 rho)",
        ),
        "attitude_errors.png": _errors_figure(
            plt, run, out, range(3, 6), "attitude_errors.png", "Attitude errors in their enforced funnels"
        ),
        "control_inputs.png": _control_figure(plt, run, out),
        "disturbance.png": _disturbance_figure(plt, run, out),
        "adaptation.png": _adaptation_figure(plt, run, out),
        "distances.png": _distance_figure(plt, run, out),
        "paths.png": _paths_figure(plt, run, out),
    }
    cascade = _cascade_figure(plt, run, out)
    platoon = any(p is not None for p in made.values())
    # every other component's outputs (all of them in a log without platoon topics)
    comps = [(f"component {c}", component_figure(plt, run, c, out)) for c in component_names(run, foreign_only=platoon)]
    written = [p for p in made.values() if p is not None] + [p for _, p in comps if p is not None]
    if cascade is not None:
        written.append(cascade)
        comps.insert(0, ("the cascade's attitude loops: roll and pitch against desired, Psi, thrust margin", cascade))
    missing = list(run.missing) + [f"figure {name} ({what})" for name, what in FIGURES if made[name] is None]
    if not written and not run.metrics:
        raise CosimError(
            f"{log}: no platoon topics, no component topics and no metrics: nothing to report "
            f"(missing: {', '.join(run.missing)})"
        )
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in metrics_rows(run.metrics))
    figs = "".join(
        f"<figure><img src='{_img(p)}' width='1200'><figcaption>{html.escape(what)}</figcaption></figure>"
        for (name, what) in FIGURES
        if (p := made[name]) is not None
    )
    figs += "".join(
        f"<figure><img src='{_img(p)}' width='1200'><figcaption>{html.escape(what)}</figcaption></figure>"
        for what, p in comps
        if p is not None
    )
    miss = ("<p><b>Missing from this log:</b> " + html.escape(", ".join(missing)) + "</p>") if missing else ""
    miss += "".join(f"<p><b>Replaced:</b> {html.escape(line)}</p>" for line in replaced_notes(run.metrics))
    preset = run.metrics.get("preset")
    title = f"{run.metrics.get('scenario', run.path.stem)}" + (f" / {preset}" if preset else "")
    page = (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        "<style>body{font-family:sans-serif;max-width:1240px;margin:auto}table{border-collapse:collapse}"
        "th,td{border:1px solid #ccc;padding:4px 10px;text-align:left}</style></head><body>"
        f"<h1>{html.escape(title)}</h1><p>log: {html.escape(str(run.path))}</p><table>{rows}</table>"
        f"{miss}{figs}</body></html>"
    )
    index = out / "index.html"
    write_atomic(index, page)
    return written + [index], missing


# --- several runs ------------------------------------------------------------------------------------
def _write_tables(out: Path, header: list[str], rows: list[list[str]]) -> list[Path]:
    write_atomic(out / "compare.md", markdown.table(header, rows))
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(header)
    w.writerows(rows)
    write_atomic(out / "compare.csv", text.getvalue())
    return [out / "compare.md", out / "compare.csv"]


def _compare_components(plt, runs: list[RunLog], labels: list[str], out: Path) -> list[Path]:
    """Runs that are not all platoon runs: the component outputs they share, overlaid and tabled."""
    header, rows = shared_outputs_table(runs, labels)
    if not rows:
        raise CosimError(
            "cosim compare: the logs share no component output ("
            + "; ".join(
                f"{lab}: {', '.join(component_names(r)) or 'no /components topics'}" for lab, r in zip(labels, runs)
            )
            + ")"
        )
    from .component_figures import component_series

    keys = [r[0] for r in rows][:12]
    fig, axs = plt.subplots(len(keys), 1, figsize=(SIZE[0], max(2.0 * len(keys), 3.0)), sharex=True, squeeze=False)
    for ax, key in zip(axs[:, 0], keys):
        comp, var = key.split(".", 1)
        for run, lab in zip(runs, labels):
            t, s = component_series(run, comp)
            v = s[var]
            ax.plot(t, v if v.ndim == 1 else v[:, 0], lw=1.1, label=lab)
        ax.set_ylabel(key, fontsize=8)
    axs[0, 0].legend(fontsize=8)
    axs[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    return [_save(fig, out, "compare.png")] + _write_tables(out, header, rows)


def _labels(runs: list[RunLog]) -> list[str]:
    labels = [r.label for r in runs]
    return [lab if labels.count(lab) == 1 else r.path.stem for lab, r in zip(labels, runs)]


def comparison_table(runs: list[RunLog]) -> tuple[list[str], list[list[str]]]:
    """``(header, rows)``: one row per metric, one column per run."""
    labels = _labels(runs)
    cols = [metrics_rows(r.metrics) for r in runs]
    header = ["metric"] + labels
    return header, [[name] + [c[k][1] for c in cols] for k, (name, _) in enumerate(cols[0])]


def compare(logs: list[str | Path], out_dir: str | Path) -> list[Path]:
    """Overlaid figures and the comparison table of several runs into ``out_dir``."""
    if len(logs) < 2:
        raise CosimError("cosim compare needs at least two logs")
    runs = [read_log(p) for p in logs]
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    labels = _labels(runs)
    if not all(r.n for r in runs):  # not every run is a platoon run: compare the component outputs they share
        return _compare_components(plt, runs, labels, out)
    colors = plt.cm.tab10(np.arange(len(runs)) % 10)
    fig, axs = plt.subplots(2, 3, figsize=SIZE)
    (a, b, c), (d, e, f) = axs
    for run, lab, col in zip(runs, labels, colors):
        err = run.series("error", "delta")
        if err is not None:
            t, delta = err
            a.semilogy(t, np.linalg.norm(delta, axis=(0, 2)), color=col, lw=1.2, label=lab)
            i = min(1, run.n - 1)  # the first follower
            b.plot(t, delta[i, :, 0], color=col, lw=1.2, label=lab)
            lo, hi = run.series("error", "lower"), run.series("error", "upper")
            if lo is not None and hi is not None:
                ratio = np.maximum(delta / hi[1], delta / lo[1]).max(axis=(0, 2))
                c.plot(t, ratio, color=col, lw=1.2, label=lab)
        ctl = run.series("control", "tau")
        if ctl is not None:
            d.plot(ctl[0], np.linalg.norm(ctl[1][min(1, run.n - 1)], axis=1), color=col, lw=1.0, label=lab)
        g = run.series("control", "gamma")
        if g is not None:
            e.plot(g[0], g[1][0], color=col, lw=1.2, label=lab)
        links = run.links()
        if links is not None and run.n > 1:
            f.plot(links[0], links[1][:, 1:].min(axis=1), color=col, lw=1.2, label=lab)
    T = _T(runs[0])
    for ax in axs.flat:
        _mark_T(ax, T)
        ax.set_xlabel("t [s]")
    a.set_title("|delta| over the platoon [m, rad]")
    b.set_title("delta_x of UAV 2 [m]")
    c.set_title("max funnel ratio (< 1 inside)")
    d.set_title("|tau| of UAV 2 [N, N m]")
    e.set_title("Gamma(t)")
    f.set_title("min neighbour distance [m]")
    a.legend(fontsize=8)
    fig.suptitle("Runs side by side: " + ", ".join(labels))
    fig.tight_layout()
    written = [_save(fig, out, "compare.png")]
    header, rows = comparison_table(runs)
    return written + _write_tables(out, header, rows)
