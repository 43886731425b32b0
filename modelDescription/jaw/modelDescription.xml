<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="jaw" guid="{133be748-5c8e-361d-52a8-ba7e74d5ed90}" description="Rigid body &quot;mandible&quot; on a hinge (mass 0.2 kg, hinge inertia J = 8.442534e-4 kg m^2, axis (0, -1, 0) through (0.132658, 0, 0.133275) m) with gravity and a PD opening drive; inputs: the tissue&apos;s force and moment on it, outputs: its pose. RK4, internal step &lt;= 1 ms." generationTool="hydrostat-fmu 0.1.0" version="0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="jaw" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m/rad">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Life cycle: instantiation, initialisation, reset, termination, FMU state save and restore"/>
    <Category name="logStep" description="One line per communication step: time, internal steps, QP status, tracking error"/>
    <Category name="logStatusWarning" description="Messages with status fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages with status fmi2Discard (a step that could not be completed)"/>
    <Category name="logStatusError" description="Messages with status fmi2Error: why a call was refused or failed"/>
    <Category name="logStatusFatal" description="Messages with status fmi2Fatal"/>
    <Category name="logAll" description="All of the categories above"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 -->
    <ScalarVariable name="h" valueReference="1" description="Internal step of the RK4 integration (0 &lt; h &lt;= 0.001 s; default 0.001 s: RK4 error ~1e-6 relative for the 30 rad/s drive loop); a communication step is split into equal steps no longer than h" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.001" unit="s" max="0.001"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="drive_on" valueReference="2" description="true: the jaw-opening PD drive acts (kp (q_ref - q) + kd (q_ref&apos; - q&apos;) + J q_ref&apos;&apos; - tau_w(q_ref)); false: no drive, the body swings under gravity and the load" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="drive.amplitude" valueReference="3" description="Final opening A of the reference q_ref(t) = A s^2 (3 - 2 s), s = clamp((t - start)/duration, 0, 1) (default from the hinge file: 0.20944 rad)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.20944" unit="rad"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="drive.start" valueReference="4" description="Time at which q_ref starts to move (default from the hinge file: 0.1 s)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.1" unit="s"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="drive.duration" valueReference="5" description="Duration (&gt; 0) of the q_ref ramp (default from the hinge file: 0.5 s)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.5" unit="s"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="drive.kp" valueReference="6" description="Stiffness of the PD drive (default from the hinge file: 0.8 N.m/rad, with kd a critically damped ~30 rad/s loop)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.8" unit="N.m/rad" min="0.0"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="drive.kd" valueReference="7" description="Damping of the PD drive (default from the hinge file: 0.05 N.m.s/rad)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.05" unit="N.m.s/rad" min="0.0"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="jaw.angle" valueReference="100" description="Hinge angle q, right-handed about the axis (0, -1, 0); q &gt; 0 opens the jaw; 0 at the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="jaw.angular_velocity" valueReference="101" description="Hinge angular velocity dq/dt" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="jaw.angle_ref" valueReference="102" description="The drive&apos;s reference q_ref(t) at the current time (also when the drive is off)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="jaw.drive_torque" valueReference="103" description="Torque of the drive about the axis at the current state (0 when drive_on is false)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="jaw.gravity_torque" valueReference="104" description="Torque of the body&apos;s weight about the axis at the current angle" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="jaw.load_torque" valueReference="105" description="Torque about the axis of the current jaw.force / jaw.moment inputs (what the next step applies)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="jaw.position.x" valueReference="5000000" description="Position x of the frame origin: the hinge point (0.132658, 0, 0.133275) m, constant (its derivative is 0)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="jaw.position.y" valueReference="5000001" description="Position y of the frame origin: the hinge point (0.132658, 0, 0.133275) m, constant (its derivative is 0)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="jaw.position.z" valueReference="5000002" description="Position z of the frame origin: the hinge point (0.132658, 0, 0.133275) m, constant (its derivative is 0)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="jaw.rotation.x" valueReference="5000003" description="Rotation vector x of the body about the frame origin, world axes: q * axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="jaw.rotation.y" valueReference="5000004" description="Rotation vector y of the body about the frame origin, world axes: q * axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="jaw.rotation.z" valueReference="5000005" description="Rotation vector z of the body about the frame origin, world axes: q * axis" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="jaw.force.x" valueReference="5000006" description="Force x that the tissue exerts on the body (world axes), held over the next step; only its moment matters on the hinge" causality="input" variability="continuous">
      <Real start="0.0" unit="N"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="jaw.force.y" valueReference="5000007" description="Force y that the tissue exerts on the body (world axes), held over the next step; only its moment matters on the hinge" causality="input" variability="continuous">
      <Real start="0.0" unit="N"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="jaw.force.z" valueReference="5000008" description="Force z that the tissue exerts on the body (world axes), held over the next step; only its moment matters on the hinge" causality="input" variability="continuous">
      <Real start="0.0" unit="N"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="jaw.moment.x" valueReference="5000009" description="Moment x of the tissue&apos;s action on the body about jaw.position (the hinge point), world axes, held over the next step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="jaw.moment.y" valueReference="5000010" description="Moment y of the tissue&apos;s action on the body about jaw.position (the hinge point), world axes, held over the next step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="jaw.moment.z" valueReference="5000011" description="Moment z of the tissue&apos;s action on the body about jaw.position (the hinge point), world axes, held over the next step" causality="input" variability="continuous">
      <Real start="0.0" unit="N.m"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="jaw.rotation_rate.x" valueReference="5000012" description="Time derivative x of jaw.rotation: dq/dt * axis (for the input derivatives of a tissue&apos;s frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="jaw.rotation_rate.y" valueReference="5000013" description="Time derivative y of jaw.rotation: dq/dt * axis (for the input derivatives of a tissue&apos;s frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="jaw.rotation_rate.z" valueReference="5000014" description="Time derivative z of jaw.rotation: dq/dt * axis (for the input derivatives of a tissue&apos;s frame)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies="20 21 22 23 24 25"/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies="3 4 5"/>
      <Unknown index="11" dependencies="2 3 4 5 6 7"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies="20 21 22 23 24 25"/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
