<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="CartPole"
  guid="{67ac7ae4-c24d-4d8b-9c36-47ac94d82a4e}"
  description="Cart-pole (prismatic-revolute chain) with viscous friction; derivatives by recursive Newton-Euler"
  generationTool="CartPole build.py"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <ModelExchange modelIdentifier="CartPole" completedIntegratorStepNotNeeded="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>

  <CoSimulation modelIdentifier="CartPole" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>

  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
  </UnitDefinitions>

  <TypeDefinitions>
    <SimpleType name="Integrator" description="Co-Simulation integrator">
      <Enumeration>
        <Item name="explicit" value="1" description="Dormand-Prince 5(4), an explicit embedded Runge-Kutta pair with error control (the default)"/>
        <Item name="cvode" value="2" description="SUNDIALS CVODE, BDF with the analytic Jacobian, for stiff parameter sets (shipped binaries only)"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Life-cycle events"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors: refused calls and values, failed steps"/>
    <Category name="logCalls" description="API calls"/>
    <Category name="logIntegrator" description="Co-Simulation: the integrator's work in each step (steps, rejected steps, evaluations, convergence failures)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>

  <ModelVariables>
    <ScalarVariable name="m1" valueReference="0" causality="parameter" variability="fixed" description="Cart mass (finite, &gt; 0)">
      <Real min="0" unit="kg" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="m2" valueReference="1" causality="parameter" variability="fixed" description="Tip mass (finite, &gt;= 0; m2 + m_rod &gt; 0)">
      <Real min="0" unit="kg" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="l" valueReference="2" causality="parameter" variability="fixed" description="Rod length (finite, &gt; 0)">
      <Real min="0" unit="m" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="3" causality="parameter" variability="fixed" description="Gravitational acceleration (finite)">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="fp" valueReference="4" causality="parameter" variability="fixed" description="Viscous friction of the rail (finite, &gt;= 0)">
      <Real min="0" unit="N.s/m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="fa" valueReference="5" causality="parameter" variability="fixed" description="Viscous friction of the hinge (finite, &gt;= 0)">
      <Real min="0" unit="N.m.s/rad" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="rtol" valueReference="6" causality="parameter" variability="fixed" description="Relative tolerance of the Co-Simulation integrator (a tolerance the importer passes, fmi2SetupExperiment or fmi3EnterInitializationMode, takes precedence)">
      <Real min="0" max="1" unit="1" start="1e-12"/>
    </ScalarVariable>
    <ScalarVariable name="q1" valueReference="7" causality="output" variability="continuous" initial="exact" description="Cart position">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q2" valueReference="8" causality="output" variability="continuous" initial="exact" description="Pendulum angle, 0 = upright, positive tilts the tip toward +q1">
      <Real unit="rad" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="qd1" valueReference="9" causality="output" variability="continuous" initial="exact" description="Cart velocity">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd2" valueReference="10" causality="output" variability="continuous" initial="exact" description="Pendulum angular velocity">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="der(q1)" valueReference="11" causality="local" variability="continuous" description="Derivative of q1">
      <Real unit="m/s" derivative="8"/>
    </ScalarVariable>
    <ScalarVariable name="der(q2)" valueReference="12" causality="local" variability="continuous" description="Derivative of q2">
      <Real unit="rad/s" derivative="9"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd1)" valueReference="13" causality="local" variability="continuous" description="Cart acceleration">
      <Real unit="m/s2" derivative="10"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd2)" valueReference="14" causality="local" variability="continuous" description="Pendulum angular acceleration">
      <Real unit="rad/s2" derivative="11"/>
    </ScalarVariable>
    <ScalarVariable name="tau1" valueReference="15" causality="input" variability="continuous" description="Force on the cart">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tau2" valueReference="16" causality="input" variability="continuous" description="Torque at the hinge">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="E" valueReference="17" causality="output" variability="continuous" initial="calculated" description="Total mechanical energy, potential zero at the pivot height">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="tip_x" valueReference="18" causality="output" variability="continuous" initial="calculated" description="Horizontal tip position, q1 + l*sin(q2)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tip_y" valueReference="19" causality="output" variability="continuous" initial="calculated" description="Tip height above the pivot, l*cos(q2)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q1_start" valueReference="20" causality="parameter" variability="fixed" description="Initial cart position (finite): q1 takes it at initialization; before initialization q1 and q1_start are one value, setting either sets both">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q2_start" valueReference="21" causality="parameter" variability="fixed" description="Initial pendulum angle (finite): q2 takes it at initialization; before initialization q2 and q2_start are one value, setting either sets both">
      <Real unit="rad" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="qd1_start" valueReference="22" causality="parameter" variability="fixed" description="Initial cart velocity (finite): qd1 takes it at initialization; before initialization qd1 and qd1_start are one value, setting either sets both">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd2_start" valueReference="23" causality="parameter" variability="fixed" description="Initial pendulum angular velocity (finite): qd2 takes it at initialization; before initialization qd2 and qd2_start are one value, setting either sets both">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="integrator" valueReference="0" causality="parameter" variability="fixed" description="Co-Simulation integrator: 1 = explicit (Dormand-Prince 5(4), default), 2 = cvode (CVODE BDF, for stiff parameter sets)">
      <Enumeration declaredType="Integrator" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="m_rod" valueReference="24" causality="parameter" variability="fixed" description="Mass of the rod, uniform from the hinge to the tip (finite, &gt;= 0; m2 + m_rod &gt; 0)">
      <Real min="0" unit="kg" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="8" dependencies="8"/>
      <Unknown index="9" dependencies="9"/>
      <Unknown index="10" dependencies="10"/>
      <Unknown index="11" dependencies="11"/>
      <Unknown index="18" dependencies="9 10 11"/>
      <Unknown index="19" dependencies="8 9"/>
      <Unknown index="20" dependencies="9"/>
    </Outputs>
    <Derivatives>
      <Unknown index="12" dependencies="10"/>
      <Unknown index="13" dependencies="11"/>
      <Unknown index="14" dependencies="9 10 11 16 17"/>
      <Unknown index="15" dependencies="9 10 11 16 17"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="12"/>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
