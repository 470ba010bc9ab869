<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="CartDoublePole"
  guid="{7651a863-ae57-4f0f-9001-dc6f1e2c66d7}"
  description="Double inverted pendulum on a cart (prismatic-revolute-revolute chain) with viscous friction; derivatives by recursive Newton-Euler"
  generationTool="CartPole build.py"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <ModelExchange modelIdentifier="CartDoublePole" completedIntegratorStepNotNeeded="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true"/>

  <CoSimulation modelIdentifier="CartDoublePole" canHandleVariableCommunicationStepSize="true"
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
    <ScalarVariable name="m2" valueReference="1" causality="parameter" variability="fixed" description="Point mass at the end of pole 1 (finite, &gt;= 0; m2 + m_rod2 &gt; 0)">
      <Real min="0" unit="kg" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="m3" valueReference="2" causality="parameter" variability="fixed" description="Point mass at the end of pole 2 (finite, &gt;= 0; m3 + m_rod3 &gt; 0)">
      <Real min="0" unit="kg" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="m_rod2" valueReference="3" causality="parameter" variability="fixed" description="Mass of pole 1's rod, uniform from its hinge to its end (finite, &gt;= 0; m2 + m_rod2 &gt; 0)">
      <Real min="0" unit="kg" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="m_rod3" valueReference="4" causality="parameter" variability="fixed" description="Mass of pole 2's rod, uniform from its hinge to its end (finite, &gt;= 0; m3 + m_rod3 &gt; 0)">
      <Real min="0" unit="kg" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="l2" valueReference="5" causality="parameter" variability="fixed" description="Length of pole 1, from the hinge on the cart to the hinge of pole 2 (finite, &gt; 0)">
      <Real min="0" unit="m" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="l3" valueReference="6" causality="parameter" variability="fixed" description="Length of pole 2 (finite, &gt; 0)">
      <Real min="0" unit="m" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="7" causality="parameter" variability="fixed" description="Gravitational acceleration (finite)">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="fp" valueReference="8" causality="parameter" variability="fixed" description="Viscous friction of the rail (finite, &gt;= 0)">
      <Real min="0" unit="N.s/m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="fa2" valueReference="9" causality="parameter" variability="fixed" description="Viscous friction of the hinge of pole 1 on the cart (finite, &gt;= 0)">
      <Real min="0" unit="N.m.s/rad" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="fa3" valueReference="10" causality="parameter" variability="fixed" description="Viscous friction of the hinge between the poles (finite, &gt;= 0)">
      <Real min="0" unit="N.m.s/rad" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="rtol" valueReference="11" causality="parameter" variability="fixed" description="Relative tolerance of the Co-Simulation integrator (a tolerance the importer passes, fmi2SetupExperiment or fmi3EnterInitializationMode, takes precedence)">
      <Real min="0" max="1" unit="1" start="1e-12"/>
    </ScalarVariable>
    <ScalarVariable name="q1" valueReference="12" causality="output" variability="continuous" initial="exact" description="Cart position">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q2" valueReference="13" causality="output" variability="continuous" initial="exact" description="Angle of pole 1, 0 = upright, positive tilts its end toward +q1">
      <Real unit="rad" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="q3" valueReference="14" causality="output" variability="continuous" initial="exact" description="Angle of pole 2 relative to pole 1, 0 = in line with pole 1, positive turns it the way positive q2 turns pole 1">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd1" valueReference="15" causality="output" variability="continuous" initial="exact" description="Cart velocity">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd2" valueReference="16" causality="output" variability="continuous" initial="exact" description="Angular velocity of pole 1">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd3" valueReference="17" causality="output" variability="continuous" initial="exact" description="Angular velocity of pole 2 relative to pole 1">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="der(q1)" valueReference="18" causality="local" variability="continuous" description="Derivative of q1">
      <Real unit="m/s" derivative="13"/>
    </ScalarVariable>
    <ScalarVariable name="der(q2)" valueReference="19" causality="local" variability="continuous" description="Derivative of q2">
      <Real unit="rad/s" derivative="14"/>
    </ScalarVariable>
    <ScalarVariable name="der(q3)" valueReference="20" causality="local" variability="continuous" description="Derivative of q3">
      <Real unit="rad/s" derivative="15"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd1)" valueReference="21" causality="local" variability="continuous" description="Cart acceleration">
      <Real unit="m/s2" derivative="16"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd2)" valueReference="22" causality="local" variability="continuous" description="Angular acceleration of pole 1">
      <Real unit="rad/s2" derivative="17"/>
    </ScalarVariable>
    <ScalarVariable name="der(qd3)" valueReference="23" causality="local" variability="continuous" description="Angular acceleration of pole 2 relative to pole 1">
      <Real unit="rad/s2" derivative="18"/>
    </ScalarVariable>
    <ScalarVariable name="tau1" valueReference="24" causality="input" variability="continuous" description="Force on the cart">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tau2" valueReference="25" causality="input" variability="continuous" description="Torque at the hinge of pole 1 on the cart">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tau3" valueReference="26" causality="input" variability="continuous" description="Torque at the hinge between the poles (on pole 2, its reaction on pole 1)">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="E" valueReference="27" causality="output" variability="continuous" initial="calculated" description="Total mechanical energy, potential zero at the height of the hinge on the cart">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="tip2_x" valueReference="28" causality="output" variability="continuous" initial="calculated" description="Horizontal position of the end of pole 1 (where m2 sits), q1 + l2*sin(q2)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tip2_y" valueReference="29" causality="output" variability="continuous" initial="calculated" description="Height of the end of pole 1 above the hinge on the cart, l2*cos(q2)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tip3_x" valueReference="30" causality="output" variability="continuous" initial="calculated" description="Horizontal position of the end of pole 2 (where m3 sits), q1 + l2*sin(q2) + l3*sin(q2 + q3)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tip3_y" valueReference="31" causality="output" variability="continuous" initial="calculated" description="Height of the end of pole 2 above the hinge on the cart, l2*cos(q2) + l3*cos(q2 + q3)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="q1_start" valueReference="32" causality="parameter" variability="fixed" description="Initial cart position (finite): q1 takes it at initialization; before initialization q1 and q1_start are one value, setting either sets both">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q2_start" valueReference="33" causality="parameter" variability="fixed" description="Initial angle of pole 1 (finite): q2 takes it at initialization; before initialization q2 and q2_start are one value, setting either sets both">
      <Real unit="rad" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="q3_start" valueReference="34" causality="parameter" variability="fixed" description="Initial angle of pole 2 relative to pole 1 (finite): q3 takes it at initialization; before initialization q3 and q3_start are one value, setting either sets both">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd1_start" valueReference="35" causality="parameter" variability="fixed" description="Initial cart velocity (finite): qd1 takes it at initialization; before initialization qd1 and qd1_start are one value, setting either sets both">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd2_start" valueReference="36" causality="parameter" variability="fixed" description="Initial angular velocity of pole 1 (finite): qd2 takes it at initialization; before initialization qd2 and qd2_start are one value, setting either sets both">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd3_start" valueReference="37" causality="parameter" variability="fixed" description="Initial angular velocity of pole 2 relative to pole 1 (finite): qd3 takes it at initialization; before initialization qd3 and qd3_start are one value, setting either sets both">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="integrator" valueReference="0" causality="parameter" variability="fixed" description="Co-Simulation integrator: 1 = explicit (Dormand-Prince 5(4), default), 2 = cvode (CVODE BDF, for stiff parameter sets)">
      <Enumeration declaredType="Integrator" start="1"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="13" dependencies="13"/>
      <Unknown index="14" dependencies="14"/>
      <Unknown index="15" dependencies="15"/>
      <Unknown index="16" dependencies="16"/>
      <Unknown index="17" dependencies="17"/>
      <Unknown index="18" dependencies="18"/>
      <Unknown index="28" dependencies="14 15 16 17 18"/>
      <Unknown index="29" dependencies="13 14"/>
      <Unknown index="30" dependencies="14"/>
      <Unknown index="31" dependencies="13 14 15"/>
      <Unknown index="32" dependencies="14 15"/>
    </Outputs>
    <Derivatives>
      <Unknown index="19" dependencies="16"/>
      <Unknown index="20" dependencies="17"/>
      <Unknown index="21" dependencies="18"/>
      <Unknown index="22" dependencies="14 15 16 17 18 25 26 27"/>
      <Unknown index="23" dependencies="14 15 16 17 18 25 26 27"/>
      <Unknown index="24" dependencies="14 15 16 17 18 25 26 27"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
