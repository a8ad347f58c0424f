<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="PdController" guid="{3c8a1e7d-92b4-4f6a-8d05-6e1b7c2a4f33}"
  description="A PD law on the spacing to the predecessor with gravity compensation (plain C, FMI 2.0 co-simulation): u = m g e_z - kp (x - xp - offset) - kd (v - vp), computed in doStep(t, h) from the inputs at t and held over the step"
  author="uav-platoon-cosim" license="BSD-3-Clause" generationTool="gcc + hand-written model description"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="PdController" canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="x[1]" valueReference="0" causality="input" variability="continuous" description="own coordinate, x">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x[2]" valueReference="1" causality="input" variability="continuous" description="own coordinate, y">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x[3]" valueReference="2" causality="input" variability="continuous" description="own coordinate, z">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x[4]" valueReference="3" causality="input" variability="continuous" description="own coordinate, phi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x[5]" valueReference="4" causality="input" variability="continuous" description="own coordinate, theta">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x[6]" valueReference="5" causality="input" variability="continuous" description="own coordinate, psi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="v[1]" valueReference="6" causality="input" variability="continuous" description="own velocity, x">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="v[2]" valueReference="7" causality="input" variability="continuous" description="own velocity, y">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="v[3]" valueReference="8" causality="input" variability="continuous" description="own velocity, z">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="v[4]" valueReference="9" causality="input" variability="continuous" description="own velocity, phi">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="v[5]" valueReference="10" causality="input" variability="continuous" description="own velocity, theta">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="v[6]" valueReference="11" causality="input" variability="continuous" description="own velocity, psi">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="xp[1]" valueReference="12" causality="input" variability="continuous" description="predecessor coordinate, x">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="xp[2]" valueReference="13" causality="input" variability="continuous" description="predecessor coordinate, y">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="xp[3]" valueReference="14" causality="input" variability="continuous" description="predecessor coordinate, z">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="xp[4]" valueReference="15" causality="input" variability="continuous" description="predecessor coordinate, phi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="xp[5]" valueReference="16" causality="input" variability="continuous" description="predecessor coordinate, theta">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="xp[6]" valueReference="17" causality="input" variability="continuous" description="predecessor coordinate, psi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vp[1]" valueReference="18" causality="input" variability="continuous" description="predecessor velocity, x">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vp[2]" valueReference="19" causality="input" variability="continuous" description="predecessor velocity, y">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vp[3]" valueReference="20" causality="input" variability="continuous" description="predecessor velocity, z">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vp[4]" valueReference="21" causality="input" variability="continuous" description="predecessor velocity, phi">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vp[5]" valueReference="22" causality="input" variability="continuous" description="predecessor velocity, theta">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vp[6]" valueReference="23" causality="input" variability="continuous" description="predecessor velocity, psi">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u[1]" valueReference="24" causality="output" variability="continuous" initial="calculated" description="commanded generalized force, x">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="u[2]" valueReference="25" causality="output" variability="continuous" initial="calculated" description="commanded generalized force, y">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="u[3]" valueReference="26" causality="output" variability="continuous" initial="calculated" description="commanded generalized force, z">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="u[4]" valueReference="27" causality="output" variability="continuous" initial="calculated" description="commanded generalized force, phi">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="u[5]" valueReference="28" causality="output" variability="continuous" initial="calculated" description="commanded generalized force, theta">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="u[6]" valueReference="29" causality="output" variability="continuous" initial="calculated" description="commanded generalized force, psi">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="kp[1]" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="proportional gain on the spacing error, x">
      <Real start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="kp[2]" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="proportional gain on the spacing error, y">
      <Real start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="kp[3]" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="proportional gain on the spacing error, z">
      <Real start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="kp[4]" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="proportional gain on the spacing error, phi">
      <Real start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="kp[5]" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="proportional gain on the spacing error, theta">
      <Real start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="kp[6]" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="proportional gain on the spacing error, psi">
      <Real start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="kd[1]" valueReference="36" causality="parameter" variability="fixed" initial="exact" description="derivative gain on the relative velocity, x">
      <Real start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="kd[2]" valueReference="37" causality="parameter" variability="fixed" initial="exact" description="derivative gain on the relative velocity, y">
      <Real start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="kd[3]" valueReference="38" causality="parameter" variability="fixed" initial="exact" description="derivative gain on the relative velocity, z">
      <Real start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="kd[4]" valueReference="39" causality="parameter" variability="fixed" initial="exact" description="derivative gain on the relative velocity, phi">
      <Real start="4.0"/>
    </ScalarVariable>
    <ScalarVariable name="kd[5]" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="derivative gain on the relative velocity, theta">
      <Real start="4.0"/>
    </ScalarVariable>
    <ScalarVariable name="kd[6]" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="derivative gain on the relative velocity, psi">
      <Real start="4.0"/>
    </ScalarVariable>
    <ScalarVariable name="offset[1]" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="desired offset to the predecessor, x">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="offset[2]" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="desired offset to the predecessor, y">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="offset[3]" valueReference="44" causality="parameter" variability="fixed" initial="exact" description="desired offset to the predecessor, z">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="offset[4]" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="desired offset to the predecessor, phi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="offset[5]" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="desired offset to the predecessor, theta">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="offset[6]" valueReference="47" causality="parameter" variability="fixed" initial="exact" description="desired offset to the predecessor, psi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="48" causality="parameter" variability="fixed" initial="exact" description="mass for the gravity compensation">
      <Real unit="kg" start="5.0"/>
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="49" causality="parameter" variability="fixed" initial="exact" description="gravity along world -z">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="25" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24"/>
      <Unknown index="26" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24"/>
      <Unknown index="27" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24"/>
      <Unknown index="28" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24"/>
      <Unknown index="29" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24"/>
      <Unknown index="30" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="25" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="26" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="27" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="28" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="29" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
      <Unknown index="30" dependencies="1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
