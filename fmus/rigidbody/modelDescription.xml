<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="RigidBody" guid="{9d3f0c52-4b7e-4e0b-a7c1-2f7e6b9d1a11}"
  description="A rigid body in ZYX Euler coordinates q = [x, y, z, phi, theta, psi] written out by hand (plain C, FMI 2.0 co-simulation, no Pinocchio): M(q) q'' + C(q, q') q' + G = u - drag(q') - d(t), one classic RK4 step per communication step"
  author="uav-platoon-cosim" license="BSD-3-Clause" generationTool="gcc + hand-written model description"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="RigidBody" canHandleVariableCommunicationStepSize="true"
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
    <ScalarVariable name="q[1]" valueReference="0" causality="output" variability="continuous" initial="calculated" description="generalized coordinate, x">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q[2]" valueReference="1" causality="output" variability="continuous" initial="calculated" description="generalized coordinate, y">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q[3]" valueReference="2" causality="output" variability="continuous" initial="calculated" description="generalized coordinate, z">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q[4]" valueReference="3" causality="output" variability="continuous" initial="calculated" description="generalized coordinate, phi">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q[5]" valueReference="4" causality="output" variability="continuous" initial="calculated" description="generalized coordinate, theta">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="q[6]" valueReference="5" causality="output" variability="continuous" initial="calculated" description="generalized coordinate, psi">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="qd[1]" valueReference="6" causality="output" variability="continuous" initial="calculated" description="generalized velocity, x">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd[2]" valueReference="7" causality="output" variability="continuous" initial="calculated" description="generalized velocity, y">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd[3]" valueReference="8" causality="output" variability="continuous" initial="calculated" description="generalized velocity, z">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd[4]" valueReference="9" causality="output" variability="continuous" initial="calculated" description="generalized velocity, phi">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd[5]" valueReference="10" causality="output" variability="continuous" initial="calculated" description="generalized velocity, theta">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qd[6]" valueReference="11" causality="output" variability="continuous" initial="calculated" description="generalized velocity, psi">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="qdd[1]" valueReference="12" causality="output" variability="continuous" initial="calculated" description="generalized acceleration under the held force, x">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="qdd[2]" valueReference="13" causality="output" variability="continuous" initial="calculated" description="generalized acceleration under the held force, y">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="qdd[3]" valueReference="14" causality="output" variability="continuous" initial="calculated" description="generalized acceleration under the held force, z">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="qdd[4]" valueReference="15" causality="output" variability="continuous" initial="calculated" description="generalized acceleration under the held force, phi">
      <Real unit="rad/s2"/>
    </ScalarVariable>
    <ScalarVariable name="qdd[5]" valueReference="16" causality="output" variability="continuous" initial="calculated" description="generalized acceleration under the held force, theta">
      <Real unit="rad/s2"/>
    </ScalarVariable>
    <ScalarVariable name="qdd[6]" valueReference="17" causality="output" variability="continuous" initial="calculated" description="generalized acceleration under the held force, psi">
      <Real unit="rad/s2"/>
    </ScalarVariable>
    <ScalarVariable name="u[1]" valueReference="18" causality="input" variability="continuous" description="applied generalized force, x">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u[2]" valueReference="19" causality="input" variability="continuous" description="applied generalized force, y">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u[3]" valueReference="20" causality="input" variability="continuous" description="applied generalized force, z">
      <Real unit="N" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u[4]" valueReference="21" causality="input" variability="continuous" description="applied generalized force, phi">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u[5]" valueReference="22" causality="input" variability="continuous" description="applied generalized force, theta">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u[6]" valueReference="23" causality="input" variability="continuous" description="applied generalized force, psi">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="mass">
      <Real unit="kg" start="5.0"/>
    </ScalarVariable>
    <ScalarVariable name="inertia[1]" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="rotational inertia about the centre of mass, body axes, Ixx">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="inertia[2]" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="rotational inertia about the centre of mass, body axes, Iyy">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="inertia[3]" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="rotational inertia about the centre of mass, body axes, Izz">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="inertia[4]" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="rotational inertia about the centre of mass, body axes, Ixy">
      <Real unit="kg.m2" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="inertia[5]" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="rotational inertia about the centre of mass, body axes, Ixz">
      <Real unit="kg.m2" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="inertia[6]" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="rotational inertia about the centre of mass, body axes, Iyz">
      <Real unit="kg.m2" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="gravity along world -z">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="d_lin[1]" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="linear drag coefficient, x">
      <Real start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="d_lin[2]" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="linear drag coefficient, y">
      <Real start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="d_lin[3]" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="linear drag coefficient, z">
      <Real start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="d_lin[4]" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="linear drag coefficient, phi">
      <Real start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="d_lin[5]" valueReference="36" causality="parameter" variability="fixed" initial="exact" description="linear drag coefficient, theta">
      <Real start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="d_lin[6]" valueReference="37" causality="parameter" variability="fixed" initial="exact" description="linear drag coefficient, psi">
      <Real start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="d_quad[1]" valueReference="38" causality="parameter" variability="fixed" initial="exact" description="quadratic drag coefficient, x">
      <Real start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="d_quad[2]" valueReference="39" causality="parameter" variability="fixed" initial="exact" description="quadratic drag coefficient, y">
      <Real start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="d_quad[3]" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="quadratic drag coefficient, z">
      <Real start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="d_quad[4]" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="quadratic drag coefficient, phi">
      <Real start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="d_quad[5]" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="quadratic drag coefficient, theta">
      <Real start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="d_quad[6]" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="quadratic drag coefficient, psi">
      <Real start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="disturbance_scale" valueReference="44" causality="parameter" variability="fixed" initial="exact" description="scale of the paper's Section 5 disturbance (0, the default: none; the default experiment is then a 10 s fall under drag from rest, which runs to its end)">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="q0[1]" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="initial coordinate, x">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="q0[2]" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="initial coordinate, y">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="q0[3]" valueReference="47" causality="parameter" variability="fixed" initial="exact" description="initial coordinate, z">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="q0[4]" valueReference="48" causality="parameter" variability="fixed" initial="exact" description="initial coordinate, phi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="q0[5]" valueReference="49" causality="parameter" variability="fixed" initial="exact" description="initial coordinate, theta">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="q0[6]" valueReference="50" causality="parameter" variability="fixed" initial="exact" description="initial coordinate, psi">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="qd0[1]" valueReference="51" causality="parameter" variability="fixed" initial="exact" description="initial velocity, x">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="qd0[2]" valueReference="52" causality="parameter" variability="fixed" initial="exact" description="initial velocity, y">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="qd0[3]" valueReference="53" causality="parameter" variability="fixed" initial="exact" description="initial velocity, z">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="qd0[4]" valueReference="54" causality="parameter" variability="fixed" initial="exact" description="initial velocity, phi">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="qd0[5]" valueReference="55" causality="parameter" variability="fixed" initial="exact" description="initial velocity, theta">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="qd0[6]" valueReference="56" causality="parameter" variability="fixed" initial="exact" description="initial velocity, psi">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies="19 20 21 22 23 24"/>
      <Unknown index="14" dependencies="19 20 21 22 23 24"/>
      <Unknown index="15" dependencies="19 20 21 22 23 24"/>
      <Unknown index="16" dependencies="19 20 21 22 23 24"/>
      <Unknown index="17" dependencies="19 20 21 22 23 24"/>
      <Unknown index="18" dependencies="19 20 21 22 23 24"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="2" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="3" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="4" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="5" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="6" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="7" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="8" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="9" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="10" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="11" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="12" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57"/>
      <Unknown index="13" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 19 20 21 22 23 24"/>
      <Unknown index="14" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 19 20 21 22 23 24"/>
      <Unknown index="15" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 19 20 21 22 23 24"/>
      <Unknown index="16" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 19 20 21 22 23 24"/>
      <Unknown index="17" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 19 20 21 22 23 24"/>
      <Unknown index="18" dependencies="25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 19 20 21 22 23 24"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
