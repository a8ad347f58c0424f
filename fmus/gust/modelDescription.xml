<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Gust" guid="{5b1d3c1e-6f2a-4a55-9c1e-6a1f0d6a9a01}"
  description="1-cosine gust force (plain C, FMI 2.0 co-simulation): F = amplitude (1 - cos(2 pi (t - start) / duration)) / 2 along direction, repeated every period (0: once)"
  author="uav-platoon-cosim" license="BSD-3-Clause" generationTool="gcc + hand-written model description"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Gust" canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="force[1]" valueReference="0" causality="output" variability="continuous" initial="calculated" description="gust force along world x">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="force[2]" valueReference="1" causality="output" variability="continuous" initial="calculated" description="gust force along world y">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="force[3]" valueReference="2" causality="output" variability="continuous" initial="calculated" description="gust force along world z">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="amplitude" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="peak force">
      <Real unit="N" start="4"/>
    </ScalarVariable>
    <ScalarVariable name="start" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="start of the first gust">
      <Real unit="s" start="5"/>
    </ScalarVariable>
    <ScalarVariable name="duration" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="length of one gust (> 0)">
      <Real unit="s" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="period" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="repeat period (0: once, else >= duration)">
      <Real unit="s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="direction[1]" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="gust direction (normalised), x">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="direction[2]" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="gust direction (normalised), y">
      <Real start="1"/>
    </ScalarVariable>
    <ScalarVariable name="direction[3]" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="gust direction (normalised), z">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="test hook: doStep fails from this time on (negative: never)">
      <Real unit="s" start="-1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="4 5 6 7 8 9 10"/>
      <Unknown index="2" dependencies="4 5 6 7 8 9 10"/>
      <Unknown index="3" dependencies="4 5 6 7 8 9 10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
