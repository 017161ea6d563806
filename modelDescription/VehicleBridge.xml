<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated from the variable table in src/fmi2/variables.rs; do not edit. -->
<!-- Regenerate with: cargo run -p fmu-build -- --write-model-description -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="VehicleBridge"
  guid="{881738c3-b1ce-fb96-6021-0001936c4ec1}"
  description="A two-degree-of-freedom vehicle (mass, pitch inertia, two spring-dashpot axles) crossing a simply supported Euler-Bernoulli beam at constant speed; modal beam, generalized-alpha time stepping"
  version="0.1.0"
  generationTool="vbi fmu-build"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="VehicleBridge"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="N.m2"><BaseUnit kg="1" m="3" s="-2"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Calls that return fmi2Error or fmi2Fatal, with the reason (always logged)"/>
    <Category name="logStatusWarning" description="Calls that succeed with a remark, e.g. a parameter set out of its range"/>
    <Category name="logEvents" description="Life-cycle events: instantiation, initialization, termination, reset, FMU state save/restore"/>
    <Category name="logAll" description="Every message of every category"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3.51841" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="vehicle.mass" valueReference="0" description="Vehicle body mass M" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0.001" max="100000000.0" start="28950.0"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="vehicle.inertia" valueReference="1" description="Vehicle pitch inertia J about its centre of gravity" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.001" max="10000000000.0" start="60312.5"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="vehicle.stiffness" valueReference="2" description="Suspension spring stiffness k per axle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" min="0.001" max="100000000000000.0" start="880000.0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="vehicle.damping" valueReference="3" description="Suspension dashpot coefficient c per axle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0.0" max="10000000000.0" start="60000.0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="vehicle.wheelbase" valueReference="4" description="Wheelbase W between rear and front axle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.0001" max="10000.0" start="12.6"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="vehicle.speed" valueReference="5" description="Constant vehicle speed v" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="0.01" max="10000.0" start="55.6"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="beam.length" valueReference="6" description="Span L of the simply supported beam" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.01" max="100000.0" start="105.0"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="beam.area" valueReference="7" description="Cross-sectional area A" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" min="1e-6" max="10000.0" start="26.15"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="beam.density" valueReference="8" description="Density rho (mass per length rho*A)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" min="0.001" max="1000000.0" start="2400.0"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="beam.EI" valueReference="9" description="Bending stiffness EI" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m2" min="0.001" max="1e16" start="6280000000000.0"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="beam.modes" valueReference="10" description="Number of modes sin(n*pi*x/L) in the modal sum" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="1000" start="5"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="beam.dampingRatio" valueReference="11" description="Modal damping ratio zeta, the same for every mode" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="gravity" valueReference="12" description="Gravitational acceleration g" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="0.0" max="1000.0" start="9.81"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="contact.totalDerivative" valueReference="13" description="true: dashpot rate is the total derivative dw/dt + v*dw/dx under the axle; false: the thesis&apos; partial derivative" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="solver.step" valueReference="14" description="Internal integration step; 0 selects the automatic step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="solver.rhoInfinity" valueReference="15" description="Generalized-alpha spectral radius at infinite frequency (1 = Newmark average acceleration)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="Q1" valueReference="1000" description="Contact force Q1 of the rear axle (at x_rear)" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="Q2" valueReference="1001" description="Contact force Q2 of the front axle (at x_front)" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="w_mid" valueReference="1002" description="Beam deflection at mid-span w(L/2, t)" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="u" valueReference="1003" description="Vertical displacement u of the vehicle&apos;s centre of gravity" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="theta" valueReference="1004" description="Pitch rotation theta of the vehicle body" causality="output" variability="continuous">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="a_mid" valueReference="1005" description="Beam acceleration at mid-span d2w/dt2(L/2, t)" causality="output" variability="continuous">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="M_mid" valueReference="1006" description="Bending moment at mid-span M(L/2, t) = -EI d2w/dx2" causality="output" variability="continuous">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="x_front" valueReference="1007" description="Position of the front axle along the beam, v*t" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="x_rear" valueReference="1008" description="Position of the rear axle along the beam, v*t - W" causality="output" variability="continuous">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="w_mid_rate" valueReference="1009" description="Beam velocity at mid-span dw/dt(L/2, t)" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="u_rate" valueReference="1010" description="Vertical velocity du/dt of the vehicle&apos;s centre of gravity" causality="output" variability="continuous">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="theta_rate" valueReference="1011" description="Pitch rate dtheta/dt of the vehicle body" causality="output" variability="continuous">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="V_mid" valueReference="1012" description="Shear force at mid-span V(L/2, t) = -EI d3w/dx3" causality="output" variability="continuous">
      <Real unit="N"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="20" dependencies=""/>
      <Unknown index="21" dependencies=""/>
      <Unknown index="22" dependencies=""/>
      <Unknown index="23" dependencies=""/>
      <Unknown index="24" dependencies=""/>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
