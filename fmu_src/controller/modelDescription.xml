<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="CartPoleController"
  guid="{cc2340c7-be03-4678-b3ed-49fbb3a71797}"
  description="Swing-up (energy pumping) and LQR balance controller for the CartPole FMU; connect by equal names"
  generationTool="CartPole build.py"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation modelIdentifier="CartPoleController" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
    <Unit name="1/s2"><BaseUnit s="-2"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.s/rad"><BaseUnit kg="1" m="1" s="-1" rad="-1"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N/rad"><BaseUnit kg="1" m="1" s="-2" rad="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/(s2.J)"><BaseUnit kg="-1" m="-1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logEvents" description="Life-cycle events"/>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusError" description="Errors: refused calls and values"/>
    <Category name="logCalls" description="API calls"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>

  <ModelVariables>
    <ScalarVariable name="m1" valueReference="0" causality="parameter" variability="fixed" description="Cart mass the controller is designed for (finite, &gt; 0)">
      <Real min="0" unit="kg" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="m2" valueReference="1" causality="parameter" variability="fixed" description="Tip mass the controller is designed for (finite, &gt;= 0; m2 + m_rod &gt; 0)">
      <Real min="0" unit="kg" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="l" valueReference="2" causality="parameter" variability="fixed" description="Rod length the controller is designed for (finite, &gt; 0)">
      <Real min="0" unit="m" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="3" causality="parameter" variability="fixed" description="Gravity the controller is designed for (finite)">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="fp" valueReference="4" causality="parameter" variability="fixed" description="Rail friction the controller is designed for (finite, &gt;= 0)">
      <Real min="0" unit="N.s/m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="fa" valueReference="5" causality="parameter" variability="fixed" description="Hinge friction the controller is designed for (finite, &gt;= 0)">
      <Real min="0" unit="N.m.s/rad" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="u_max" valueReference="6" causality="parameter" variability="tunable" description="Actuator limit: |tau1| never exceeds it (finite, &gt; 0)">
      <Real min="0" unit="N" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="k_energy" valueReference="7" causality="parameter" variability="fixed" description="Swing-up gain: pivot acceleration per joule of energy error">
      <Real min="0" unit="m/(s2.J)" start="50.0"/>
    </ScalarVariable>
    <ScalarVariable name="a_swing" valueReference="8" causality="parameter" variability="fixed" description="Largest pivot acceleration the energy pump asks for">
      <Real min="0" unit="m/s2" start="6.0"/>
    </ScalarVariable>
    <ScalarVariable name="k_cart" valueReference="9" causality="parameter" variability="fixed" description="Cart position spring during swing-up (keeps the cart on the track)">
      <Real min="0" unit="1/s2" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="d_cart" valueReference="10" causality="parameter" variability="fixed" description="Cart velocity damper during swing-up">
      <Real min="0" unit="1/s" start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="energy_margin" valueReference="11" causality="parameter" variability="fixed" description="Swing-up energy target above the upright rest level, in units of (m2 + m_rod/2)*g*l">
      <Real min="0" unit="1" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="kick" valueReference="12" causality="parameter" variability="fixed" description="Pivot acceleration that starts a pendulum resting exactly hanging down">
      <Real min="0" unit="m/s2" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="theta_catch" valueReference="13" causality="parameter" variability="fixed" description="Balance takes over when |wrap(q2)| falls below this angle">
      <Real min="0" unit="rad" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="theta_release" valueReference="14" causality="parameter" variability="fixed" description="Swing-up takes over again when |wrap(q2)| exceeds this angle (&gt; theta_catch)">
      <Real unit="rad" start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="Q_q1" valueReference="15" causality="parameter" variability="fixed" description="LQR weight on q1">
      <Real min="0" unit="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_q2" valueReference="16" causality="parameter" variability="fixed" description="LQR weight on q2">
      <Real min="0" unit="1" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_qd1" valueReference="17" causality="parameter" variability="fixed" description="LQR weight on qd1">
      <Real min="0" unit="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_qd2" valueReference="18" causality="parameter" variability="fixed" description="LQR weight on qd2">
      <Real min="0" unit="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="R_tau1" valueReference="19" causality="parameter" variability="fixed" description="LQR weight on tau1 (&gt; 0)">
      <Real min="0" unit="1" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="q1" valueReference="20" causality="input" variability="continuous" description="Cart position (from the plant)">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q2" valueReference="21" causality="input" variability="continuous" description="Pendulum angle, 0 = upright (from the plant)">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd1" valueReference="22" causality="input" variability="continuous" description="Cart velocity (from the plant)">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd2" valueReference="23" causality="input" variability="continuous" description="Pendulum angular velocity (from the plant)">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tau1" valueReference="24" causality="output" variability="continuous" initial="calculated" description="Force on the cart, |tau1| &lt;= u_max">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="tau2" valueReference="25" causality="output" variability="continuous" initial="calculated" description="Torque at the hinge (always 0)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="energy_error" valueReference="26" causality="output" variability="continuous" initial="calculated" description="Pendulum energy minus its upright rest energy">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="K_q1" valueReference="27" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on q1: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_qd1 qd1 + K_qd2 qd2) in balance">
      <Real unit="N/m"/>
    </ScalarVariable>
    <ScalarVariable name="K_q2" valueReference="28" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on q2: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_qd1 qd1 + K_qd2 qd2) in balance">
      <Real unit="N/rad"/>
    </ScalarVariable>
    <ScalarVariable name="K_qd1" valueReference="29" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on qd1: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_qd1 qd1 + K_qd2 qd2) in balance">
      <Real unit="N.s/m"/>
    </ScalarVariable>
    <ScalarVariable name="K_qd2" valueReference="30" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on qd2: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_qd1 qd1 + K_qd2 qd2) in balance">
      <Real unit="N.s/rad"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="0" causality="output" variability="discrete" initial="calculated" description="Active mode: 0 = swing-up, 1 = balance">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="m_rod" valueReference="31" causality="parameter" variability="fixed" description="Rod mass the controller is designed for, uniform from the hinge to the tip (finite, &gt;= 0; m2 + m_rod &gt; 0)">
      <Real min="0" unit="kg" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="25" dependencies="21 22 23 24"/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies="22 24"/>
      <Unknown index="32" dependencies="22"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
