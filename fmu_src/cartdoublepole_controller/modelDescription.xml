<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="CartDoublePoleController"
  guid="{4bb49570-e582-472e-8999-c23dc6983430}"
  description="LQR balance controller for the CartDoublePole FMU (double inverted pendulum on a cart); connect by equal names"
  generationTool="CartPole build.py"
  variableNamingConvention="structured"
  numberOfEventIndicators="0">

  <CoSimulation modelIdentifier="CartDoublePoleController" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>

  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N.s/rad"><BaseUnit kg="1" m="1" s="-1" rad="-1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N/rad"><BaseUnit kg="1" m="1" s="-2" rad="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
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
    <ScalarVariable name="m2" valueReference="1" causality="parameter" variability="fixed" description="Point mass at the end of the first pole the controller is designed for (finite, &gt;= 0; m2 + m_rod2 &gt; 0)">
      <Real min="0" unit="kg" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="m3" valueReference="2" causality="parameter" variability="fixed" description="Point mass at the end of the second pole the controller is designed for (finite, &gt;= 0; m3 + m_rod3 &gt; 0)">
      <Real min="0" unit="kg" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="m_rod2" valueReference="3" causality="parameter" variability="fixed" description="Mass of the first pole's rod, uniform along it, the controller is designed for (finite, &gt;= 0; m2 + m_rod2 &gt; 0)">
      <Real min="0" unit="kg" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="m_rod3" valueReference="4" causality="parameter" variability="fixed" description="Mass of the second pole's rod, uniform along it, the controller is designed for (finite, &gt;= 0; m3 + m_rod3 &gt; 0)">
      <Real min="0" unit="kg" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="l2" valueReference="5" causality="parameter" variability="fixed" description="Length of the first pole the controller is designed for (finite, &gt; 0)">
      <Real min="0" unit="m" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="l3" valueReference="6" causality="parameter" variability="fixed" description="Length of the second pole the controller is designed for (finite, &gt; 0)">
      <Real min="0" unit="m" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="7" causality="parameter" variability="fixed" description="Gravity the controller is designed for (finite)">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="fp" valueReference="8" causality="parameter" variability="fixed" description="Rail friction the controller is designed for (finite, &gt;= 0)">
      <Real min="0" unit="N.s/m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="fa2" valueReference="9" causality="parameter" variability="fixed" description="Friction of the first hinge (cart to first pole) the controller is designed for (finite, &gt;= 0)">
      <Real min="0" unit="N.m.s/rad" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="fa3" valueReference="10" causality="parameter" variability="fixed" description="Friction of the second hinge (first to second pole) the controller is designed for (finite, &gt;= 0)">
      <Real min="0" unit="N.m.s/rad" start="0.005"/>
    </ScalarVariable>
    <ScalarVariable name="u_max" valueReference="11" causality="parameter" variability="tunable" description="Actuator limit: |tau1| never exceeds it (finite, &gt; 0)">
      <Real min="0" unit="N" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_q1" valueReference="12" causality="parameter" variability="fixed" description="LQR weight on q1 (finite, &gt;= 0)">
      <Real min="0" unit="1" start="300.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_q2" valueReference="13" causality="parameter" variability="fixed" description="LQR weight on q2 (finite, &gt;= 0)">
      <Real min="0" unit="1" start="100.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_q3" valueReference="14" causality="parameter" variability="fixed" description="LQR weight on q3 (finite, &gt;= 0)">
      <Real min="0" unit="1" start="100.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_qd1" valueReference="15" causality="parameter" variability="fixed" description="LQR weight on qd1 (finite, &gt;= 0)">
      <Real min="0" unit="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_qd2" valueReference="16" causality="parameter" variability="fixed" description="LQR weight on qd2 (finite, &gt;= 0)">
      <Real min="0" unit="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="Q_qd3" valueReference="17" causality="parameter" variability="fixed" description="LQR weight on qd3 (finite, &gt;= 0)">
      <Real min="0" unit="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="R_tau1" valueReference="18" causality="parameter" variability="fixed" description="LQR weight on tau1 (finite, &gt; 0)">
      <Real min="0" unit="1" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="q1" valueReference="19" causality="input" variability="continuous" description="Cart position (from the plant)">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q2" valueReference="20" causality="input" variability="continuous" description="First pole's angle, 0 = upright (from the plant)">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="q3" valueReference="21" causality="input" variability="continuous" description="Second pole's angle relative to the first, 0 = in line (from the plant)">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd1" valueReference="22" causality="input" variability="continuous" description="Cart velocity (from the plant)">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd2" valueReference="23" causality="input" variability="continuous" description="First pole's angular velocity (from the plant)">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="qd3" valueReference="24" causality="input" variability="continuous" description="Second pole's angular velocity relative to the first (from the plant)">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="tau1" valueReference="25" causality="output" variability="continuous" initial="calculated" description="Force on the cart, |tau1| &lt;= u_max">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="tau2" valueReference="26" causality="output" variability="continuous" initial="calculated" description="Torque at the first hinge (always 0)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="tau3" valueReference="27" causality="output" variability="continuous" initial="calculated" description="Torque at the second hinge (always 0)">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="K_q1" valueReference="28" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on q1: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_q3 wrap(q3) + K_qd1 qd1 + K_qd2 qd2 + K_qd3 qd3)">
      <Real unit="N/m"/>
    </ScalarVariable>
    <ScalarVariable name="K_q2" valueReference="29" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on q2: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_q3 wrap(q3) + K_qd1 qd1 + K_qd2 qd2 + K_qd3 qd3)">
      <Real unit="N/rad"/>
    </ScalarVariable>
    <ScalarVariable name="K_q3" valueReference="30" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on q3: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_q3 wrap(q3) + K_qd1 qd1 + K_qd2 qd2 + K_qd3 qd3)">
      <Real unit="N/rad"/>
    </ScalarVariable>
    <ScalarVariable name="K_qd1" valueReference="31" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on qd1: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_q3 wrap(q3) + K_qd1 qd1 + K_qd2 qd2 + K_qd3 qd3)">
      <Real unit="N.s/m"/>
    </ScalarVariable>
    <ScalarVariable name="K_qd2" valueReference="32" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on qd2: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_q3 wrap(q3) + K_qd1 qd1 + K_qd2 qd2 + K_qd3 qd3)">
      <Real unit="N.s/rad"/>
    </ScalarVariable>
    <ScalarVariable name="K_qd3" valueReference="33" causality="calculatedParameter" variability="fixed" initial="calculated" description="LQR gain on qd3: tau1 = -(K_q1 q1 + K_q2 wrap(q2) + K_q3 wrap(q3) + K_qd1 qd1 + K_qd2 qd2 + K_qd3 qd3)">
      <Real unit="N.s/rad"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="26" dependencies="20 21 22 23 24 25"/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
