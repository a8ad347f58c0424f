"""SSP packages as other tools write them: external .ssv and .ssm files, transformations, units,
nested systems, OSP's annotations, no DefaultExperiment. The packages are written here, around the
C test FMU ``Conformance`` (every FMI 2.0 type), so the suite stands alone."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cosim.core.errors import SSPError
from cosim.core.ssp_read import read_ssp
from cosim.platoon.components.fmu_catalogue import builtin_path
from cosim.platoon.running.run import run_ssp

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"


def _conn(name: str, kind: str, unit: str | None = None, typ: str = "Real") -> str:
    u = f' unit="{unit}"' if unit else ""
    return f'<ssd:Connector name="{name}" kind="{kind}"><ssc:{typ}{u}/></ssd:Connector>'


SSV_A = f"""<?xml version="1.0"?>
<ssv:ParameterSet xmlns:ssv="{SSV}" version="1.0" name="a-values"><ssv:Parameters>
  <ssv:Parameter name="a.gain"><ssv:Real value="0.25"/></ssv:Parameter>
  <ssv:Parameter name="a.real_in"><ssv:Real value="1.25"/></ssv:Parameter>
  <ssv:Parameter name="a.int_in"><ssv:Integer value="3"/></ssv:Parameter>
  <ssv:Parameter name="other.x"><ssv:Real value="99"/></ssv:Parameter>
</ssv:Parameters></ssv:ParameterSet>"""

SSM_A = f"""<?xml version="1.0"?>
<ssm:ParameterMapping xmlns:ssm="{SSM}" xmlns:ssc="{SSC}" version="1.0">
  <ssm:MappingEntry source="gain" target="offset"><ssc:LinearTransformation factor="2" offset="0"/></ssm:MappingEntry>
</ssm:ParameterMapping>"""


def _ssd(experiment: bool = True, extra_element: str = "", outer_transform: str = "") -> str:
    exp = (
        (
            '<ssd:DefaultExperiment startTime="0" stopTime="1"><ssd:Annotations><ssc:Annotation '
            'type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/>'
            "</osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>"
        )
        if experiment
        else ""
    )
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="{SSD}" xmlns:ssc="{SSC}" xmlns:ssv="{SSV}" xmlns:osp="{OSP}"
    version="1.0" name="foreign">
  <ssd:System name="top">
    <ssd:Elements>
      <ssd:Component name="a" source="resources/Conformance.fmu">
        <ssd:Connectors>{_conn("real_out", "output", "km/h")}{_conn("int_out", "output", typ="Integer")}
          {_conn("bool_out", "output", typ="Boolean")}</ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/a.ssv" prefix="a.">
            <ssd:ParameterMapping source="resources/a.ssm"/>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:System name="sub">
        <ssd:Connectors>{_conn("u", "input", "m/s")}{_conn("y", "output")}</ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="sub-values"><ssv:Parameters>
            <ssv:Parameter name="b.offset"><ssv:Real value="10"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
        <ssd:Elements>
          <ssd:Component name="b" source="resources/Conformance.fmu">
            <ssd:Connectors>{_conn("real_in", "input", "m/s")}{_conn("real_out", "output")}</ssd:Connectors>
            <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
              <osp:StepSizeHint value="0.2"/></ssc:Annotation></ssd:Annotations>
          </ssd:Component>
        </ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startConnector="u" endElement="b" endConnector="real_in"/>
          <ssd:Connection startElement="b" startConnector="real_out" endConnector="y"/>
        </ssd:Connections>
      </ssd:System>
      <ssd:Component name="b2" source="resources/Conformance.fmu"/>
      {extra_element}
    </ssd:Elements>
    <ssd:Connectors>{_conn("out", "output")}</ssd:Connectors>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="real_out" endElement="sub" endConnector="u">
        {outer_transform or '<ssc:LinearTransformation factor="2" offset="1"/>'}
      </ssd:Connection>
      <ssd:Connection startElement="a" startConnector="bool_out" endElement="b2" endConnector="bool_in">
        <ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>
          <ssc:MapEntry source="false" target="true"/></ssc:BooleanMappingTransformation>
      </ssd:Connection>
      <ssd:Connection startElement="a" startConnector="int_out" endElement="b2" endConnector="real_in">
        <ssc:LinearTransformation factor="0.5" offset="0"/>
      </ssd:Connection>
      <ssd:Connection startElement="sub" startConnector="y" endConnector="out"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="km/h"><ssc:BaseUnit m="1" s="-1" factor="0.2777777777777778"/></ssc:Unit>
    <ssc:Unit name="m/s"><ssc:BaseUnit m="1" s="-1"/></ssc:Unit>
  </ssd:Units>
  {exp}
</ssd:SystemStructureDescription>"""


def _package(tmp: Path, ssd: str, name: str = "foreign.ssp") -> Path:
    p = tmp / name
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(builtin_path("Conformance"), "resources/Conformance.fmu")
        z.writestr("resources/a.ssv", SSV_A)
        z.writestr("resources/a.ssm", SSM_A)
    return p


def test_foreign_package_runs_with_ssv_ssm_transformations_units_and_a_nested_system(tmp_path):
    pkg = read_ssp(_package(tmp_path, _ssd()))
    try:
        desc = pkg.description
        by = {c.name: c for c in desc.components}
        assert sorted(by) == ["a", "b2", "sub.b"]
        assert by["a"].parameters == {"offset": 0.5} and by["a"].input_starts == {"real_in": 1.25, "int_in": 3.0}
        assert by["sub.b"].parameters == {"offset": 10.0} and by["sub.b"].period == 0.2
        (outer,) = [c for c in desc.connections if c.dst == "sub.b"]
        # 2 x + 1 [km/h] in m/s
        assert outer.transform.factor == pytest.approx(2 / 3.6) and outer.transform.offset == pytest.approx(1 / 3.6)
        assert pkg.outputs == {"out": "sub.b.real_out"} and pkg.notes == []  # the package's output, through sub.y
    finally:
        pkg.cleanup()
    out = run_ssp(_package(tmp_path, _ssd(), "run.ssp"), tmp_path / "run.mcap")
    assert out.result.status == "ok", out.result.failure
    from cosim.platoon.review.logread import read_log

    log = read_log(tmp_path / "run.mcap")
    last = {name: log.messages[f"/components/{name}"][-1] for name in ("a", "b2", "sub.b")}
    assert last["a"]["real_out"] == 1.75 and last["a"]["int_out"] == 4 and last["a"]["bool_out"] is False
    assert last["sub.b"]["real_out"] == pytest.approx(11.25)  # (2 * 1.75 + 1) km/h = 1.25 m/s, + 10
    assert last["b2"]["real_out"] == 2.5 and last["b2"]["bool_out"] is True  # int 4 * 0.5 + 0.5; false mapped to true
    assert log.messages["/components/a"][-1]["t"] == pytest.approx(1.0)


def test_a_package_without_experiment_asks_for_it(tmp_path):
    p = _package(tmp_path, _ssd(experiment=False))
    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "run", str(p), "-o", str(tmp_path / "x.mcap")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "give --set run.t_stop=... --set run.h=..." in r.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            str(p),
            "-o",
            str(tmp_path / "x.mcap"),
            "--set",
            "run.t_stop=0.4",
            "--set",
            "run.h=0.1",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    # cosim check reads the package as the run does, with the same --set
    check = [sys.executable, "-m", "cosim.platoon.cli", "check", str(p)]
    r = subprocess.run(check, capture_output=True, text=True)
    assert r.returncode == 2 and "give --set run.t_stop=... --set run.h=..." in r.stderr
    r = subprocess.run([*check, "--set", "run.t_stop=0.4", "--set", "run.h=0.1"], capture_output=True, text=True)
    assert r.returncode == 0 and "ok (" in r.stdout and "0.4 s at h = 0.1 s" in r.stdout, r.stderr


@pytest.mark.parametrize(
    "extra,transform,needle",
    [
        ('<ssd:SignalDictionaryReference name="dict" dictionary="d"/>', "", "signal dictionaries are not supported"),
        ("", "<ssc:EnumerationMappingTransformation/>", "ssc:EnumerationMappingTransformation is not supported"),
        (
            '<ssd:Component name="c" source="resources/a.ssv" type="application/x-ssp-definition"/>',
            "",
            "type 'application/x-ssp-definition' is not supported",
        ),
    ],
)
def test_what_cannot_run_is_refused_at_load_by_name(tmp_path, extra, transform, needle):
    with pytest.raises(SSPError, match=needle):
        read_ssp(_package(tmp_path, _ssd(extra_element=extra, outer_transform=transform)))


def test_our_export_writes_osp_namespace(tmp_path):
    from cosim.core.ssp import NS

    assert NS["osp"] == OSP


def _ports_ssd(bind_input: bool = True) -> str:
    """OMSimulator's ``import_export_parameters`` test package, around Conformance: the top system's
    input and parameter connectors, given values by the system's bindings, feed a component's input
    and override its own parameter binding; one passes through a nested system to a parameter; the
    component's output is the top system's output."""
    bound_input = '<ssv:Parameter name="Input_cref"><ssv:Real value="-20"/></ssv:Parameter>' if bind_input else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="{SSD}" xmlns:ssc="{SSC}" xmlns:ssv="{SSV}" xmlns:osp="{OSP}"
    version="1.0" name="import_export_parameters">
  <ssd:System name="co_sim">
    <ssd:Connectors>{_conn("Input_cref", "input")}{_conn("Output_cref", "output")}{_conn("k_cref", "parameter")}
      {_conn("T_cref", "parameter")}</ssd:Connectors>
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="parameters"><ssv:Parameters>
        <ssv:Parameter name="k_cref"><ssv:Real value="30"/></ssv:Parameter>
        <ssv:Parameter name="T_cref"><ssv:Real value="20"/></ssv:Parameter>{bound_input}
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="addP" source="resources/Conformance.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="parameters"><ssv:Parameters>
            <ssv:Parameter name="offset"><ssv:Real value="10"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:System name="foo">
        <ssd:Connectors>{_conn("F_cref", "parameter")}</ssd:Connectors>
        <ssd:Elements><ssd:Component name="addI" source="resources/Conformance.fmu"/></ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startConnector="F_cref" endElement="addI" endConnector="offset">
            <ssc:LinearTransformation factor="2" offset="1"/></ssd:Connection>
        </ssd:Connections>
      </ssd:System>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="" startConnector="k_cref" endElement="addP" endConnector="offset"/>
      <ssd:Connection startElement="" startConnector="Input_cref" endElement="addP" endConnector="real_in"/>
      <ssd:Connection startElement="" startConnector="T_cref" endElement="foo" endConnector="F_cref"/>
      <ssd:Connection startElement="addP" startConnector="real_out" endElement="" endConnector="Output_cref"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.4"><ssd:Annotations><ssc:Annotation
    type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/>
    </osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"""


def test_system_connectors_carry_their_values_and_name_the_package_outputs(tmp_path):
    """As OMSimulator runs its ``import_export_parameters`` package: ``addP.y`` (here ``real_out``) is
    ``Input_cref + k_cref`` = -20 + 30, not the component's own values; nothing is dropped."""
    pkg = read_ssp(_package(tmp_path, _ports_ssd()))
    try:
        by = {c.name: c for c in pkg.description.components}
        assert by["addP"].parameters == {"offset": 30.0} and by["addP"].input_starts == {"real_in": -20.0}
        assert by["foo.addI"].parameters == {"offset": 41.0}  # 2 * 20 + 1 through the nested system
        assert pkg.outputs == {"Output_cref": "addP.real_out"}
        assert pkg.notes == []
    finally:
        pkg.cleanup()
    out = run_ssp(_package(tmp_path, _ports_ssd(), "run.ssp"), tmp_path / "run.mcap")
    assert out.result.status == "ok", out.result.failure
    from cosim.platoon.review.logread import read_log

    assert read_log(tmp_path / "run.mcap").messages["/components/addP"][-1]["real_out"] == 10.0


def test_a_system_input_that_feeds_without_a_value_is_refused_by_name(tmp_path):
    with pytest.raises(SSPError, match=r"system connector \(top system\)\.Input_cref .* feeds addP\.real_in"):
        read_ssp(_package(tmp_path, _ports_ssd(bind_input=False)))
