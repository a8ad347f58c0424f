"""The conformance table: FMUs that other people wrote, run by us in every mode, held against FMPy's
``simulate_fmu``, their own reference results and OSP libcosim (``cosim conformance DIR``).

Modes: alone (``cosim run X.fmu``), as an ``[[fmu]]`` beside the paper platoon, wired to another FMU
(Dahlquist into Feedthrough), and in an SSP package (ours and libcosim). Each number is the largest
absolute difference over every numeric output and every common time point.
"""

from __future__ import annotations

import csv
import math
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...core.fmu import open_fmu
from ...core.fmu_run import capped_experiment, default_experiment, run_fmu
from ...core.fmu_variables import fmu_variables
from ..review import markdown as md

#: [s] a default experiment longer than this runs to it (Roberts's is 1e8 s at an internal step of
#: 1e-3 s: 1e11 steps)
CAP = 10.0


@dataclass
class Row:
    version: str
    model: str
    alone: str = "-"
    vs_fmpy: str = "-"
    vs_reference: str = "-"
    in_paper: str = "-"
    in_ssp: str = "-"
    libcosim: str = "-"
    model_exchange: str = "-"  # its model-exchange interface, Euler in our component, against FMPy's ME Euler
    notes: list[str] = field(default_factory=list)


def _table(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(rows[0]):
        try:
            out[name] = np.array(
                [float(r[j]) if r[j] not in ("true", "false") else float(r[j] == "true") for r in rows[1:]]
            )
        except ValueError:
            continue  # strings, binaries, arrays written as "1 2 3"
    return out


def _max_diff(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> tuple[float, int, int]:
    """``(largest |a - b| over the common columns at the common times, columns, points)``."""
    ta, tb = np.round(a["time"], 9), np.round(b["time"], 9)
    _, ia, ib = np.intersect1d(ta, tb, return_indices=True)
    cols = [c for c in a if c != "time" and c in b]
    if not cols or not ia.size:
        return math.nan, len(cols), int(ia.size)
    return max(float(np.max(np.abs(a[c][ia] - b[c][ib]))) for c in cols), len(cols), int(ia.size)


def _fmt(d: float, cols: int, points: int) -> str:
    return "no common output" if not cols else f"{d:.2g} ({cols} outputs, {points} points)"


def _fmpy_table(path: Path, h: float, t_stop: float, me: bool = False) -> dict[str, np.ndarray]:
    """FMPy's run at step ``h``: co-simulation, or (``me``) model exchange with its Euler at ``h``,
    each time's last row (FMPy records an event's time twice, before and after it)."""
    import fmpy

    if me:
        res = fmpy.simulate_fmu(
            str(path), fmi_type="ModelExchange", solver="Euler", step_size=h, output_interval=h, stop_time=t_stop
        )
        t = np.round(res["time"], 9)
        res = res[np.append(t[1:] != t[:-1], True)]
    else:
        res = fmpy.simulate_fmu(str(path), step_size=h, output_interval=h, stop_time=t_stop)
    out = {}
    for name in res.dtype.names:
        col = res[name]
        if col.dtype.kind not in "fiub":
            continue
        col = col.astype(float)
        if col.ndim == 1:
            out[name] = col
        else:
            out.update({f"{name}[{j + 1}]": col[:, j] for j in range(col.shape[1])})
    return out


def conformance(folder: Path, results: Path | None = None, engines: bool = True) -> list[Row]:
    """One row per FMU of ``folder`` (``fmi2/*.fmu``, ``fmi3/*.fmu`` or ``*.fmu``)."""
    from ..running.run import run_scenario
    from ..scenario.model import load_scenario

    files = sorted(folder.glob("fmi*/*.fmu")) or sorted(folder.glob("*.fmu"))
    rows = []
    work = Path(tempfile.mkdtemp(prefix="cosim_conformance_"))
    try:
        for path in files:
            version = path.parent.name if path.parent.name.startswith("fmi") else ""
            row = Row(version, path.stem)
            rows.append(row)
            try:
                _, md = open_fmu(path)
            except Exception as exc:
                row.alone = f"refused: {str(exc).split(': ', 1)[-1]}"
                continue
            t0, t1, h = default_experiment(md)
            experiment = capped_experiment(md, CAP)
            if experiment:
                t1, h = experiment["t_stop"], experiment.get("h", h)
                row.notes.append(f"run to {t1:g} s at h = {h:g} s, not its default {default_experiment(md)[1]:g} s")
            ours_csv = work / f"{version}-{path.stem}.csv"
            try:
                res, _ = run_fmu(path, experiment, csv_path=ours_csv)
            except Exception as exc:
                row.alone = f"refused: {exc}"
                continue
            row.alone = (
                ("ok" if res.terminated_by is None else f"ok, terminated at {res.t_end:g} s")
                if res.status == "ok"
                else f"{res.status}: {res.failure}"
            )
            ours = _table(ours_csv)
            row.vs_fmpy = _fmt(*_max_diff(ours, _fmpy_table(path, h, t1)))
            if md.modelExchange is not None:
                row.model_exchange = _model_exchange(path, experiment, work, h, t1)
            ref = results / f"{path.stem}_out.csv" if results is not None else None
            if ref is not None and ref.is_file():
                row.vs_reference = _fmt(*_max_diff(ours, _table(ref)))
            # beside the paper platoon, 0.05 s
            shutil.copy(path, work / "x.fmu")
            (work / "s.toml").write_text(
                '[run]\nname = "conformance"\nt_stop = 0.05\n\n[[fmu]]\nname = "x"\npath = "x.fmu"\n'
            )
            out = run_scenario(load_scenario(str(work / "s.toml")), log_path=None)
            row.in_paper = "ok" if out.result.status == "ok" else f"{out.result.status}: {out.result.failure}"
            if engines:
                row.in_ssp, row.libcosim = _ssp_modes(path, work, ours, t0, h, t1)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def _model_exchange(path: Path, experiment: dict, work: Path, h: float, t_stop: float) -> str:
    """The FMU's model-exchange interface alone, Euler at ``h`` in our component, against FMPy's."""
    me_csv = work / f"me-{path.parent.name}-{path.stem}.csv"
    try:
        res, _ = run_fmu(path, experiment, csv_path=me_csv, integration={"interface": "me", "solver": "euler"})
    except Exception as exc:
        return f"refused: {exc}"
    if res.status != "ok":
        return f"{res.status}: {str(res.failure).split(': ', 2)[-1]}"[:120]
    return _fmt(*_max_diff(_table(me_csv), _fmpy_table(path, h, t_stop, me=True)))


def _ssp_modes(
    path: Path, work: Path, ours: dict[str, np.ndarray], t0: float, h: float, t_stop: float
) -> tuple[str, str]:
    """The FMU alone in an SSP package: our run of it, and libcosim's, against our run alone."""
    from ...core.engines import run_in_subprocess
    from ...core.ssp import write_ssp
    from ...core.system import ComponentSpec, SystemDescription

    _, md = open_fmu(path)
    reals = [s for v in fmu_variables(md)[0] if v.causality == "output" and v.kind == "real" for s in v.scalar_names()]
    desc = SystemDescription("conformance", (ComponentSpec("x", "fmu", source=str(path)),), (), t0, t_stop, h, "jacobi")
    ssp = write_ssp(desc, lambda spec: Path(str(spec.source)), work / "x.ssp")
    out = []
    for engine in ("cosim", "libcosim"):
        if engine == "libcosim" and str(md.fmiVersion).startswith("3"):
            out.append("FMI 3.0: not loaded (libcosim reads FMI 1.0 and 2.0)")
            continue
        if not reals:
            out.append("no Real output to observe")
            continue
        code, run, err = run_in_subprocess(engine, ssp, [f"x.{r}" for r in reals], work / f"{engine}.npz", timeout=600)
        if run is None:
            out.append(f"failed (exit {code}): {err.strip().splitlines()[-1] if err.strip() else ''}"[:120])
            continue
        theirs = {"time": t0 + run.t, **{r: run.values[:, j] for j, r in enumerate(reals)}}  # run.t counts from 0
        out.append(_fmt(*_max_diff(ours, theirs)))
    return out[0], out[1]


def wired(folder: Path, engines: bool = True) -> list[Row]:
    """Dahlquist's ``x`` into Feedthrough's ``Float64_continuous_input`` (each FMI version present):
    our run of the two FMUs against libcosim's run of the same SSP package (Jacobi, both)."""
    from ...core.engines import run_in_subprocess
    from ...core.fmu_component import fmu_component
    from ...core.orchestrator import Orchestrator
    from ...core.ssp import write_ssp
    from ...core.system import ComponentSpec, Connection, System, SystemDescription

    rows = []
    work = Path(tempfile.mkdtemp(prefix="cosim_conformance_"))
    try:
        for version in ("fmi2", "fmi3"):
            d, f = folder / version / "Dahlquist.fmu", folder / version / "Feedthrough.fmu"
            if not (d.is_file() and f.is_file()):
                continue
            row = Row(version, "Dahlquist -> Feedthrough")
            rows.append(row)
            s = System()
            dahl, ft = s.add(fmu_component("dahl", d)), s.add(fmu_component("ft", f))
            s.connect("dahl", "x", "ft", "Float64_continuous_input")
            times, xs, ys = [], [], []

            class Rec:
                every = 1

                def start(self, *a):
                    pass

                def observe(self, k, t, system):
                    pass

                def finish(self, result):
                    pass

            class After(Rec):  # after each step, as the engines' last-value observers see it
                def observe(self, k, t, system):
                    if k:
                        times.append(t)
                        xs.append(float(dahl.outputs["x"][0]))
                        ys.append(float(ft.outputs["Float64_continuous_output"][0]))

            r = Orchestrator(s, 0.1, 0.0, 2.0, "jacobi", [After()]).run()
            row.alone = "ok" if r.status == "ok" else f"{r.status}: {r.failure}"
            ours = {"time": np.array(times), "dahl.x": np.array(xs), "ft.Float64_continuous_output": np.array(ys)}
            ok = len(ys) > 2 and np.allclose(np.array(ys)[1:], np.array(xs)[:-1])
            row.notes.append(
                "Feedthrough's output is Dahlquist's x one step earlier (Jacobi)"
                if ok
                else "Feedthrough's output does not follow Dahlquist's x"
            )
            if engines and version == "fmi2":
                desc = SystemDescription(
                    "wired",
                    (ComponentSpec("dahl", "fmu", source=str(d)), ComponentSpec("ft", "fmu", source=str(f))),
                    (Connection("dahl", "x", "ft", "Float64_continuous_input"),),
                    0.0,
                    2.0,
                    0.1,
                    "jacobi",
                )
                ssp = write_ssp(desc, lambda spec: Path(str(spec.source)), work / "wired.ssp")
                observe = ["dahl.x", "ft.Float64_continuous_output"]
                for engine, attr in (("cosim", "in_ssp"), ("libcosim", "libcosim")):
                    code, run, err = run_in_subprocess(engine, ssp, observe, work / f"{engine}.npz", timeout=600)
                    if run is None:
                        setattr(row, attr, f"failed (exit {code})")
                        continue
                    theirs = {"time": run.t, **{o: run.values[:, j] for j, o in enumerate(observe)}}
                    setattr(row, attr, _fmt(*_max_diff(ours, theirs)))
            elif engines:
                row.libcosim = "FMI 3.0: not loaded (libcosim reads FMI 1.0 and 2.0)"
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def markdown(rows: list[Row]) -> str:
    head = [
        "FMU",
        "alone",
        "alone vs FMPy",
        "alone vs reference CSV",
        "[[fmu]] in the paper run",
        "SSP (ours) vs alone",
        "SSP (libcosim) vs alone",
        "model exchange (Euler) vs FMPy's",
    ]
    cells = []
    for r in rows:
        name = f"{r.version}/{r.model}" if r.version else r.model
        if r.notes:
            name += f" ({'; '.join(r.notes)})"
        cells.append([name, r.alone, r.vs_fmpy, r.vs_reference, r.in_paper, r.in_ssp, r.libcosim, r.model_exchange])
    return md.table(head, cells)


# --- SSP features, engine by engine -------------------------------------------------------------------
_SSD_NS = (
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
    'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
    'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"'
)
_EXPERIMENT = (
    '<ssd:DefaultExperiment startTime="0" stopTime="1"><ssd:Annotations><ssc:Annotation '
    'type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/>'
    "</osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>"
)


def _params(values: dict[str, float]) -> str:
    ps = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>' for k, v in values.items())
    return (
        f'<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
        f'name="initialValues"><ssv:Parameters>{ps}</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
        "</ssd:ParameterBinding></ssd:ParameterBindings>"
    )


def _connector(name: str, kind: str, unit: str = "") -> str:
    unit_attr = f' unit="{unit}"' if unit else ""
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:Real{unit_attr}/></ssd:Connector>'


def _features() -> list[tuple[str, str, dict[str, str], float]]:
    """``(feature, SSD text, extra files, the probe c.real_out at the end)``: a -> b -> c, three
    Conformance FMUs (real_out = real_in + offset); a.real_in = 1.25, offsets 0.5 unless a feature says."""
    A = '<ssd:Component name="a" source="resources/Conformance.fmu">{conn}{params}</ssd:Component>'
    B = '<ssd:Component name="{name}" source="resources/Conformance.fmu">{conn}</ssd:Component>'
    plain = f"<ssd:Connectors>{_connector('real_out', 'output')}</ssd:Connectors>"
    ins = f"<ssd:Connectors>{_connector('real_in', 'input')}{_connector('real_out', 'output')}</ssd:Connectors>"
    a_params = _params({"real_in": 1.25})

    def ssd(elements: str, connections: str, experiment: bool = True, units: str = "") -> str:
        return (
            f'<?xml version="1.0" encoding="UTF-8"?><ssd:SystemStructureDescription {_SSD_NS} version="1.0" '
            f'name="feature"><ssd:System name="top"><ssd:Elements>{elements}</ssd:Elements><ssd:Connections>'
            f"{connections}</ssd:Connections></ssd:System>{units}{_EXPERIMENT if experiment else ''}"
            "</ssd:SystemStructureDescription>"
        )

    def con(a: str, x: str, b: str, y: str, inner: str = "") -> str:
        s = f' startElement="{a}"' if a else ""
        e = f' endElement="{b}"' if b else ""
        return f'<ssd:Connection{s} startConnector="{x}"{e} endConnector="{y}">{inner}</ssd:Connection>'

    chain = con("a", "real_out", "b", "real_in") + con("b", "real_out", "c", "real_in")
    abc = A.format(conn=plain, params=a_params) + B.format(name="b", conn=ins) + B.format(name="c", conn=ins)
    ssv = (
        '<?xml version="1.0"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameter'
        'Values" version="1.0" name="initialValues"><ssv:Parameters><ssv:Parameter name="offset"><ssv:Real '
        'value="2.0"/></ssv:Parameter><ssv:Parameter name="real_in"><ssv:Real value="1.25"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet>"
    )
    ssv_gain = ssv.replace('name="offset"', 'name="gain"')
    ssm = (
        '<?xml version="1.0"?><ssm:ParameterMapping xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructure'
        'ParameterMapping" version="1.0"><ssm:MappingEntry source="gain" target="offset"/></ssm:ParameterMapping>'
    )
    ext = '<ssd:ParameterBindings><ssd:ParameterBinding source="resources/a.ssv"{m}</ssd:ParameterBindings>'
    units = (
        '<ssd:Units><ssc:Unit name="km/h"><ssc:BaseUnit m="1" s="-1" factor="0.2777777777777778"/></ssc:Unit>'
        '<ssc:Unit name="m/s"><ssc:BaseUnit m="1" s="-1"/></ssc:Unit></ssd:Units>'
    )
    a_kmh = f"<ssd:Connectors>{_connector('real_out', 'output', 'km/h')}</ssd:Connectors>"
    b_ms = f"<ssd:Connectors>{_connector('real_in', 'input', 'm/s')}{_connector('real_out', 'output')}</ssd:Connectors>"
    sub = (
        f'<ssd:System name="sub"><ssd:Connectors>{_connector("u", "input")}{_connector("y", "output")}'
        f"</ssd:Connectors><ssd:Elements>{B.format(name='b', conn=ins)}</ssd:Elements><ssd:Connections>"
        f"{con('', 'u', 'b', 'real_in')}{con('b', 'real_out', '', 'y')}</ssd:Connections></ssd:System>"
    )
    return [
        ("inline parameter values, OSP annotations in OSP's namespace", ssd(abc, chain), {}, 2.75),
        (
            "external .ssv parameter set",
            ssd(
                A.format(conn=plain, params=ext.format(m="/>"))
                + B.format(name="b", conn=ins)
                + B.format(name="c", conn=ins),
                chain,
            ),
            {"a.ssv": ssv},
            4.25,
        ),
        (
            ".ssm parameter mapping",
            ssd(
                A.format(
                    conn=plain,
                    params=ext.format(m='><ssd:ParameterMapping source="resources/a.ssm"/></ssd:ParameterBinding>'),
                )
                + B.format(name="b", conn=ins)
                + B.format(name="c", conn=ins),
                chain,
            ),
            {"a.ssv": ssv_gain, "a.ssm": ssm},
            4.25,
        ),
        (
            "ssc:LinearTransformation (factor 2, offset 1)",
            ssd(
                abc,
                con("a", "real_out", "b", "real_in", '<ssc:LinearTransformation factor="2" offset="1"/>')
                + con("b", "real_out", "c", "real_in"),
            ),
            {},
            5.5,
        ),
        (
            "connector units km/h -> m/s",
            ssd(
                A.format(conn=a_kmh, params=a_params) + B.format(name="b", conn=b_ms) + B.format(name="c", conn=ins),
                chain,
                units=units,
            ),
            {},
            1.75 / 3.6 + 1.0,
        ),
        (
            "nested ssd:System (a -> sub.u -> b -> sub.y -> c)",
            ssd(
                A.format(conn=plain, params=a_params) + sub + B.format(name="c", conn=ins),
                con("a", "real_out", "sub", "u") + con("sub", "y", "c", "real_in"),
            ),
            {},
            2.75,
        ),
    ]


def ssp_features(engines: tuple[str, ...] = ("cosim", "libcosim", "ecos", "fmpy")) -> list[tuple[str, dict[str, str]]]:
    """Each SSP feature in a package of its own, run by each engine: what it makes of it (the probe
    ``c.real_out`` at t = 1 s against the value the feature implies)."""
    import zipfile

    from ...core.engines import run_in_subprocess
    from ..components.fmu_catalogue import builtin_path

    fmu = builtin_path("Conformance")
    out = []
    work = Path(tempfile.mkdtemp(prefix="cosim_sspfeatures_"))
    try:
        for k, (feature, ssd, files, expected) in enumerate(_features()):
            pkg = work / f"f{k}.ssp"
            with zipfile.ZipFile(pkg, "w") as z:
                z.writestr("SystemStructure.ssd", ssd)
                z.write(fmu, "resources/Conformance.fmu")
                for name, text in files.items():
                    z.writestr(f"resources/{name}", text)
            row = {}
            for engine in engines:
                code, run, err = run_in_subprocess(engine, pkg, ["c.real_out"], work / f"{engine}{k}.npz", timeout=300)
                if run is None:
                    last = [ln for ln in err.strip().splitlines() if ln.strip()]
                    row[engine] = "fails: " + (last[-1][:110] if last else f"exit {code}")
                    continue
                got = float(run.values[-1, 0])
                row[engine] = (
                    "as the standard says"
                    if abs(got - expected) < 1e-9
                    else f"runs, c.real_out = {got:.6g} (the standard: {expected:.6g})"
                )
            out.append((feature, row))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out


def features_markdown(rows: list[tuple[str, dict[str, str]]]) -> str:
    engines = list(rows[0][1]) if rows else []
    names = {"cosim": "ours", "libcosim": "OSP libcosim", "ecos": "Ecos", "fmpy": "FMPy simulate_ssp"}
    return md.table(
        ["SSP feature", *(names.get(e, e) for e in engines)],
        [[feature, *(row[e] for e in engines)] for feature, row in rows],
    )
