<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Conformance" guid="{7c2e4d1f-0b3a-4c66-8d2f-7b2e1e7bab02}"
  description="A test FMU for importers (plain C, FMI 2.0 co-simulation): every type passed through, the call sequence checked and traced, a terminate and a warning on request"
  author="uav-platoon-cosim" license="BSD-3-Clause" generationTool="gcc + hand-written model description"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Conformance" canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <TypeDefinitions>
    <SimpleType name="Mode">
      <Enumeration>
        <Item name="first" value="1"/>
        <Item name="second" value="2"/>
        <Item name="third" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors"/>
    <Category name="logStatusWarning" description="warnings"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="real_in" valueReference="0" causality="input" variability="continuous" description="Real input">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="real_out" valueReference="1" causality="output" variability="continuous" initial="calculated" description="real_in + offset">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="offset" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="added to real_in">
      <Real start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="the step that passes this time ends the simulation (fmi2Discard, fmi2Terminated); negative: never">
      <Real start="-1"/>
    </ScalarVariable>
    <ScalarVariable name="warn_at" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="the first step from this time on logs a Warning; negative: never">
      <Real start="-1"/>
    </ScalarVariable>
    <ScalarVariable name="int_in" valueReference="0" causality="input" variability="discrete" description="Integer input">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="int_out" valueReference="1" causality="output" variability="discrete" initial="calculated" description="int_in + int_step">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="int_step" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="added to int_in">
      <Integer start="1"/>
    </ScalarVariable>
    <ScalarVariable name="enum_in" valueReference="3" causality="input" variability="discrete" description="Enumeration input">
      <Enumeration declaredType="Mode" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="enum_out" valueReference="4" causality="output" variability="discrete" initial="calculated" description="enum_in">
      <Enumeration declaredType="Mode"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="an Enumeration parameter">
      <Enumeration declaredType="Mode" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="steps" valueReference="6" causality="output" variability="discrete" initial="calculated" description="steps taken">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="bool_in" valueReference="0" causality="input" variability="discrete" description="Boolean input">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="bool_out" valueReference="1" causality="output" variability="discrete" initial="calculated" description="bool_in xor invert">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="invert" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="inverts bool_out">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="str_in" valueReference="0" causality="input" variability="discrete" description="String input">
      <String start="world"/>
    </ScalarVariable>
    <ScalarVariable name="str_out" valueReference="1" causality="output" variability="discrete" initial="calculated" description="prefix + str_in">
      <String/>
    </ScalarVariable>
    <ScalarVariable name="prefix" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="put before str_in">
      <String start="hello "/>
    </ScalarVariable>
    <ScalarVariable name="trace" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="file to which every FMI call appends its name (empty: none)">
      <String start=""/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies="1"/>
      <Unknown index="7" dependencies="6"/>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="14" dependencies="13"/>
      <Unknown index="17" dependencies="16"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="1 3"/>
      <Unknown index="7" dependencies="6 8"/>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="14" dependencies="13 15"/>
      <Unknown index="17" dependencies="16 18"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
