<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="tongue_bilateral" guid="{0e1dadc5-1b56-87e7-0ab9-80f5b34c9b7e}" description="ICP/GIPSA-lab hexahedral tongue (Gérard 2002, Buchaillard et al. 2009) as distributed with ArtiSynth Models (tongue3d): Mooney-Rivlin tissue, hard incompressibility, 21 muscles of point-to-point fibres with fascicle scaling (the published toolkit&apos;s default); the left and right muscles of each pair driven together, SL alone (11 exciters). Converted by hydrostat_fmu::model::tongue from models/tongue/source; licence and citations in models/tongue/README.md. Inverse-dynamics muscle controller FMU: inputs are the target positions of the 14 points of target set &quot;tip14&quot;, outputs the activations of the 11 exciters of the model file." generationTool="hydrostat-fmu 0.1.0" version="0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="tongue_bilateral" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="0" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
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
    <ScalarVariable name="mode" valueReference="1" description="0 = inverse: the controller computes the activations that make the target points follow the target inputs; 1 = forward: the activations are the excitation inputs" causality="parameter" variability="tunable" initial="exact">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <!-- 2 -->
    <ScalarVariable name="h" valueReference="2" description="Internal time step (&gt; 0); a communication step is split into equal internal steps no longer than h" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.01" unit="s"/>
    </ScalarVariable>
    <!-- 3 -->
    <ScalarVariable name="w_motion" valueReference="3" description="Weight of the motion (tracking) term of the controller&apos;s QP" causality="parameter" variability="tunable" initial="exact">
      <Real start="1.0" min="0.0"/>
    </ScalarVariable>
    <!-- 4 -->
    <ScalarVariable name="w_l2" valueReference="4" description="L2 weight on the activations (divided by the sum of the exciter weights)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.01" min="0.0"/>
    </ScalarVariable>
    <!-- 5 -->
    <ScalarVariable name="w_damping" valueReference="5" description="Damping weight on the change of activations between steps (divided by the sum of the exciter weights)" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.01" min="0.0"/>
    </ScalarVariable>
    <!-- 6 -->
    <ScalarVariable name="chase_time" valueReference="6" description="Time constant T (&gt; 0) of the chase law v* = v_t + (x_t - x)/T" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.01" unit="s"/>
    </ScalarVariable>
    <!-- 7 -->
    <ScalarVariable name="qp_backend" valueReference="7" description="QP solver: 0 = dense active-set solver, 1 = Clarabel (interior point)" causality="parameter" variability="tunable" initial="exact">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <!-- 8 -->
    <ScalarVariable name="normalise_motion" valueReference="8" description="Scale the motion term by 1/||Hv||_F (the published normalisation)" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 9 -->
    <ScalarVariable name="hard_incompressibility" valueReference="9" description="true: one volume constraint per element; false: the material&apos;s own volumetric term only" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 10 -->
    <ScalarVariable name="post_stabilisation" valueReference="10" description="Project positions back onto the volume constraints after each step (hard incompressibility only)" causality="parameter" variability="tunable" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- 11 -->
    <ScalarVariable name="rayleigh_mass" valueReference="11" description="Rayleigh mass damping coefficient alpha" causality="parameter" variability="tunable" initial="exact">
      <Real start="40.0" unit="1/s" min="0.0"/>
    </ScalarVariable>
    <!-- 12 -->
    <ScalarVariable name="rayleigh_stiffness" valueReference="12" description="Rayleigh stiffness damping coefficient beta" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.03" unit="s" min="0.0"/>
    </ScalarVariable>
    <!-- 13 -->
    <ScalarVariable name="activation_stiffening" valueReference="13" description="Activation stiffening s: element moduli scale by 1 + s*a" causality="parameter" variability="tunable" initial="exact">
      <Real start="9.0" min="0.0"/>
    </ScalarVariable>
    <!-- 14 -->
    <ScalarVariable name="target_frame" valueReference="14" description="0 = the target inputs are world coordinates; f &gt; 0 = they are coordinates in the rest coordinates of the f-th attachment frame (1 = the first, e.g. the tongue&apos;s jaw), so the targets ride on that frame" causality="parameter" variability="tunable" initial="exact">
      <Integer start="0" min="0" max="3"/>
    </ScalarVariable>
    <!-- 15 -->
    <ScalarVariable name="matrix_reuse" valueReference="15" description="Internal steps one assembled and factorised step matrix serves: 1 = a fresh matrix every step (linearised backward Euler); N &gt; 1 = the matrix of the first of N steps is reused by the others, with each step&apos;s own forces (a lagged-Jacobian step, about half the cost of a tongue step at N = 4)" causality="parameter" variability="tunable" initial="exact">
      <Integer start="1" min="1"/>
    </ScalarVariable>
    <!-- 16 -->
    <ScalarVariable name="threads" valueReference="16" description="Threads the element loop of assembly runs on: 1 = the calling thread only; T &gt; 1 = up to T, one per 128 elements at least (a model with fewer than 256 elements stays on one; the tongue&apos;s 740 make up to 5 shares). Restoring an FMU state restores this parameter too" causality="parameter" variability="tunable" initial="exact">
      <Integer start="1" min="1"/>
    </ScalarVariable>
    <!-- 17 -->
    <ScalarVariable name="activation_time" valueReference="17" description="Activation time constant tau_act of the controller (inverse mode): in a step of h an activation rises at most to a + (1 - a)(1 - exp(-h/tau_act)), as first-order activation dynamics would; 0 = no bound" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.015" unit="s" min="0.0"/>
    </ScalarVariable>
    <!-- 18 -->
    <ScalarVariable name="deactivation_time" valueReference="18" description="Deactivation time constant tau_deact of the controller (inverse mode): in a step of h an activation falls at most to a exp(-h/tau_deact); 0 = no bound" causality="parameter" variability="tunable" initial="exact">
      <Real start="0.0" unit="s" min="0.0"/>
    </ScalarVariable>
    <!-- 19 -->
    <ScalarVariable name="target[1].x" valueReference="1000000" description="Target x position of point 1 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05944745" unit="m"/>
    </ScalarVariable>
    <!-- 20 -->
    <ScalarVariable name="target[1].y" valueReference="1000001" description="Target y position of point 1 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="-0.01018824" unit="m"/>
    </ScalarVariable>
    <!-- 21 -->
    <ScalarVariable name="target[1].z" valueReference="1000002" description="Target z position of point 1 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09591769" unit="m"/>
    </ScalarVariable>
    <!-- 22 -->
    <ScalarVariable name="target[2].x" valueReference="1000003" description="Target x position of point 2 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05896227" unit="m"/>
    </ScalarVariable>
    <!-- 23 -->
    <ScalarVariable name="target[2].y" valueReference="1000004" description="Target y position of point 2 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="-0.009875555" unit="m"/>
    </ScalarVariable>
    <!-- 24 -->
    <ScalarVariable name="target[2].z" valueReference="1000005" description="Target z position of point 2 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09923334" unit="m"/>
    </ScalarVariable>
    <!-- 25 -->
    <ScalarVariable name="target[3].x" valueReference="1000006" description="Target x position of point 3 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05803745" unit="m"/>
    </ScalarVariable>
    <!-- 26 -->
    <ScalarVariable name="target[3].y" valueReference="1000007" description="Target y position of point 3 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="-0.005951617" unit="m"/>
    </ScalarVariable>
    <!-- 27 -->
    <ScalarVariable name="target[3].z" valueReference="1000008" description="Target z position of point 3 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.100075" unit="m"/>
    </ScalarVariable>
    <!-- 28 -->
    <ScalarVariable name="target[4].x" valueReference="1000009" description="Target x position of point 4 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05782923" unit="m"/>
    </ScalarVariable>
    <!-- 29 -->
    <ScalarVariable name="target[4].y" valueReference="1000010" description="Target y position of point 4 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="-0.002570643" unit="m"/>
    </ScalarVariable>
    <!-- 30 -->
    <ScalarVariable name="target[4].z" valueReference="1000011" description="Target z position of point 4 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.1002216" unit="m"/>
    </ScalarVariable>
    <!-- 31 -->
    <ScalarVariable name="target[5].x" valueReference="1000012" description="Target x position of point 5 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05757413" unit="m"/>
    </ScalarVariable>
    <!-- 32 -->
    <ScalarVariable name="target[5].y" valueReference="1000013" description="Target y position of point 5 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- 33 -->
    <ScalarVariable name="target[5].z" valueReference="1000014" description="Target z position of point 5 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.099916" unit="m"/>
    </ScalarVariable>
    <!-- 34 -->
    <ScalarVariable name="target[6].x" valueReference="1000015" description="Target x position of point 6 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05694847" unit="m"/>
    </ScalarVariable>
    <!-- 35 -->
    <ScalarVariable name="target[6].y" valueReference="1000016" description="Target y position of point 6 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="-0.002729337" unit="m"/>
    </ScalarVariable>
    <!-- 36 -->
    <ScalarVariable name="target[6].z" valueReference="1000017" description="Target z position of point 6 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09516493" unit="m"/>
    </ScalarVariable>
    <!-- 37 -->
    <ScalarVariable name="target[7].x" valueReference="1000018" description="Target x position of point 7 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05731388" unit="m"/>
    </ScalarVariable>
    <!-- 38 -->
    <ScalarVariable name="target[7].y" valueReference="1000019" description="Target y position of point 7 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- 39 -->
    <ScalarVariable name="target[7].z" valueReference="1000020" description="Target z position of point 7 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09464" unit="m"/>
    </ScalarVariable>
    <!-- 40 -->
    <ScalarVariable name="target[8].x" valueReference="1000021" description="Target x position of point 8 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05702343" unit="m"/>
    </ScalarVariable>
    <!-- 41 -->
    <ScalarVariable name="target[8].y" valueReference="1000022" description="Target y position of point 8 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="-0.005932021" unit="m"/>
    </ScalarVariable>
    <!-- 42 -->
    <ScalarVariable name="target[8].z" valueReference="1000023" description="Target z position of point 8 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09563861" unit="m"/>
    </ScalarVariable>
    <!-- 43 -->
    <ScalarVariable name="target[9].x" valueReference="1000024" description="Target x position of point 9 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05944745" unit="m"/>
    </ScalarVariable>
    <!-- 44 -->
    <ScalarVariable name="target[9].y" valueReference="1000025" description="Target y position of point 9 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.01018824" unit="m"/>
    </ScalarVariable>
    <!-- 45 -->
    <ScalarVariable name="target[9].z" valueReference="1000026" description="Target z position of point 9 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09591769" unit="m"/>
    </ScalarVariable>
    <!-- 46 -->
    <ScalarVariable name="target[10].x" valueReference="1000027" description="Target x position of point 10 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05896227" unit="m"/>
    </ScalarVariable>
    <!-- 47 -->
    <ScalarVariable name="target[10].y" valueReference="1000028" description="Target y position of point 10 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.009875555" unit="m"/>
    </ScalarVariable>
    <!-- 48 -->
    <ScalarVariable name="target[10].z" valueReference="1000029" description="Target z position of point 10 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09923334" unit="m"/>
    </ScalarVariable>
    <!-- 49 -->
    <ScalarVariable name="target[11].x" valueReference="1000030" description="Target x position of point 11 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05803745" unit="m"/>
    </ScalarVariable>
    <!-- 50 -->
    <ScalarVariable name="target[11].y" valueReference="1000031" description="Target y position of point 11 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.005951617" unit="m"/>
    </ScalarVariable>
    <!-- 51 -->
    <ScalarVariable name="target[11].z" valueReference="1000032" description="Target z position of point 11 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.100075" unit="m"/>
    </ScalarVariable>
    <!-- 52 -->
    <ScalarVariable name="target[12].x" valueReference="1000033" description="Target x position of point 12 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05782923" unit="m"/>
    </ScalarVariable>
    <!-- 53 -->
    <ScalarVariable name="target[12].y" valueReference="1000034" description="Target y position of point 12 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.002570643" unit="m"/>
    </ScalarVariable>
    <!-- 54 -->
    <ScalarVariable name="target[12].z" valueReference="1000035" description="Target z position of point 12 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.1002216" unit="m"/>
    </ScalarVariable>
    <!-- 55 -->
    <ScalarVariable name="target[13].x" valueReference="1000036" description="Target x position of point 13 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05694847" unit="m"/>
    </ScalarVariable>
    <!-- 56 -->
    <ScalarVariable name="target[13].y" valueReference="1000037" description="Target y position of point 13 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.002729337" unit="m"/>
    </ScalarVariable>
    <!-- 57 -->
    <ScalarVariable name="target[13].z" valueReference="1000038" description="Target z position of point 13 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09516493" unit="m"/>
    </ScalarVariable>
    <!-- 58 -->
    <ScalarVariable name="target[14].x" valueReference="1000039" description="Target x position of point 14 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.05702343" unit="m"/>
    </ScalarVariable>
    <!-- 59 -->
    <ScalarVariable name="target[14].y" valueReference="1000040" description="Target y position of point 14 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.005932021" unit="m"/>
    </ScalarVariable>
    <!-- 60 -->
    <ScalarVariable name="target[14].z" valueReference="1000041" description="Target z position of point 14 of target set &quot;tip14&quot; at the communication point (start: its rest position)" causality="input" variability="continuous">
      <Real start="0.09563861" unit="m"/>
    </ScalarVariable>
    <!-- 61 -->
    <ScalarVariable name="excitation.GGP" valueReference="3000000" description="Excitation of exciter &quot;GGP&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 62 -->
    <ScalarVariable name="excitation.GGM" valueReference="3000001" description="Excitation of exciter &quot;GGM&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 63 -->
    <ScalarVariable name="excitation.GGA" valueReference="3000002" description="Excitation of exciter &quot;GGA&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 64 -->
    <ScalarVariable name="excitation.STY" valueReference="3000003" description="Excitation of exciter &quot;STY&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 65 -->
    <ScalarVariable name="excitation.GH" valueReference="3000004" description="Excitation of exciter &quot;GH&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 66 -->
    <ScalarVariable name="excitation.MH" valueReference="3000005" description="Excitation of exciter &quot;MH&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 67 -->
    <ScalarVariable name="excitation.HG" valueReference="3000006" description="Excitation of exciter &quot;HG&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 68 -->
    <ScalarVariable name="excitation.VERT" valueReference="3000007" description="Excitation of exciter &quot;VERT&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 69 -->
    <ScalarVariable name="excitation.TRANS" valueReference="3000008" description="Excitation of exciter &quot;TRANS&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 70 -->
    <ScalarVariable name="excitation.IL" valueReference="3000009" description="Excitation of exciter &quot;IL&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 71 -->
    <ScalarVariable name="excitation.SL" valueReference="3000010" description="Excitation of exciter &quot;SL&quot; in forward mode (clamped to [0, 1]; ignored in inverse mode)" causality="input" variability="continuous">
      <Real start="0.0"/>
    </ScalarVariable>
    <!-- 72 -->
    <ScalarVariable name="activation.GGP" valueReference="4000000" description="Activation of exciter &quot;GGP&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 73 -->
    <ScalarVariable name="activation.GGM" valueReference="4000001" description="Activation of exciter &quot;GGM&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 74 -->
    <ScalarVariable name="activation.GGA" valueReference="4000002" description="Activation of exciter &quot;GGA&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 75 -->
    <ScalarVariable name="activation.STY" valueReference="4000003" description="Activation of exciter &quot;STY&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 76 -->
    <ScalarVariable name="activation.GH" valueReference="4000004" description="Activation of exciter &quot;GH&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 77 -->
    <ScalarVariable name="activation.MH" valueReference="4000005" description="Activation of exciter &quot;MH&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 78 -->
    <ScalarVariable name="activation.HG" valueReference="4000006" description="Activation of exciter &quot;HG&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 79 -->
    <ScalarVariable name="activation.VERT" valueReference="4000007" description="Activation of exciter &quot;VERT&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 80 -->
    <ScalarVariable name="activation.TRANS" valueReference="4000008" description="Activation of exciter &quot;TRANS&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 81 -->
    <ScalarVariable name="activation.IL" valueReference="4000009" description="Activation of exciter &quot;IL&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 82 -->
    <ScalarVariable name="activation.SL" valueReference="4000010" description="Activation of exciter &quot;SL&quot; applied in the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real min="0.0" max="1.0"/>
    </ScalarVariable>
    <!-- 83 -->
    <ScalarVariable name="marker[1].x" valueReference="2000000" description="Actual x position of point 1 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 84 -->
    <ScalarVariable name="marker[1].y" valueReference="2000001" description="Actual y position of point 1 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 85 -->
    <ScalarVariable name="marker[1].z" valueReference="2000002" description="Actual z position of point 1 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 86 -->
    <ScalarVariable name="marker[2].x" valueReference="2000003" description="Actual x position of point 2 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 87 -->
    <ScalarVariable name="marker[2].y" valueReference="2000004" description="Actual y position of point 2 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 88 -->
    <ScalarVariable name="marker[2].z" valueReference="2000005" description="Actual z position of point 2 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 89 -->
    <ScalarVariable name="marker[3].x" valueReference="2000006" description="Actual x position of point 3 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 90 -->
    <ScalarVariable name="marker[3].y" valueReference="2000007" description="Actual y position of point 3 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 91 -->
    <ScalarVariable name="marker[3].z" valueReference="2000008" description="Actual z position of point 3 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 92 -->
    <ScalarVariable name="marker[4].x" valueReference="2000009" description="Actual x position of point 4 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 93 -->
    <ScalarVariable name="marker[4].y" valueReference="2000010" description="Actual y position of point 4 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 94 -->
    <ScalarVariable name="marker[4].z" valueReference="2000011" description="Actual z position of point 4 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 95 -->
    <ScalarVariable name="marker[5].x" valueReference="2000012" description="Actual x position of point 5 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 96 -->
    <ScalarVariable name="marker[5].y" valueReference="2000013" description="Actual y position of point 5 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 97 -->
    <ScalarVariable name="marker[5].z" valueReference="2000014" description="Actual z position of point 5 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 98 -->
    <ScalarVariable name="marker[6].x" valueReference="2000015" description="Actual x position of point 6 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 99 -->
    <ScalarVariable name="marker[6].y" valueReference="2000016" description="Actual y position of point 6 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 100 -->
    <ScalarVariable name="marker[6].z" valueReference="2000017" description="Actual z position of point 6 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 101 -->
    <ScalarVariable name="marker[7].x" valueReference="2000018" description="Actual x position of point 7 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 102 -->
    <ScalarVariable name="marker[7].y" valueReference="2000019" description="Actual y position of point 7 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 103 -->
    <ScalarVariable name="marker[7].z" valueReference="2000020" description="Actual z position of point 7 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 104 -->
    <ScalarVariable name="marker[8].x" valueReference="2000021" description="Actual x position of point 8 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 105 -->
    <ScalarVariable name="marker[8].y" valueReference="2000022" description="Actual y position of point 8 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 106 -->
    <ScalarVariable name="marker[8].z" valueReference="2000023" description="Actual z position of point 8 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 107 -->
    <ScalarVariable name="marker[9].x" valueReference="2000024" description="Actual x position of point 9 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 108 -->
    <ScalarVariable name="marker[9].y" valueReference="2000025" description="Actual y position of point 9 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 109 -->
    <ScalarVariable name="marker[9].z" valueReference="2000026" description="Actual z position of point 9 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 110 -->
    <ScalarVariable name="marker[10].x" valueReference="2000027" description="Actual x position of point 10 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 111 -->
    <ScalarVariable name="marker[10].y" valueReference="2000028" description="Actual y position of point 10 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 112 -->
    <ScalarVariable name="marker[10].z" valueReference="2000029" description="Actual z position of point 10 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 113 -->
    <ScalarVariable name="marker[11].x" valueReference="2000030" description="Actual x position of point 11 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 114 -->
    <ScalarVariable name="marker[11].y" valueReference="2000031" description="Actual y position of point 11 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 115 -->
    <ScalarVariable name="marker[11].z" valueReference="2000032" description="Actual z position of point 11 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 116 -->
    <ScalarVariable name="marker[12].x" valueReference="2000033" description="Actual x position of point 12 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 117 -->
    <ScalarVariable name="marker[12].y" valueReference="2000034" description="Actual y position of point 12 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 118 -->
    <ScalarVariable name="marker[12].z" valueReference="2000035" description="Actual z position of point 12 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 119 -->
    <ScalarVariable name="marker[13].x" valueReference="2000036" description="Actual x position of point 13 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 120 -->
    <ScalarVariable name="marker[13].y" valueReference="2000037" description="Actual y position of point 13 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 121 -->
    <ScalarVariable name="marker[13].z" valueReference="2000038" description="Actual z position of point 13 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 122 -->
    <ScalarVariable name="marker[14].x" valueReference="2000039" description="Actual x position of point 14 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 123 -->
    <ScalarVariable name="marker[14].y" valueReference="2000040" description="Actual y position of point 14 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 124 -->
    <ScalarVariable name="marker[14].z" valueReference="2000041" description="Actual z position of point 14 of target set &quot;tip14&quot;" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- 125 -->
    <ScalarVariable name="tracking_error" valueReference="100" description="RMS over the target points of |marker - target| at the end of the last internal step" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" min="0.0"/>
    </ScalarVariable>
    <!-- 126 -->
    <ScalarVariable name="qp_status" valueReference="101" description="Status of the last QP: 0 optimal, 1 iteration limit, 2 numerical failure, -1 forward mode or no step yet" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <!-- 127 -->
    <ScalarVariable name="jaw.position.x" valueReference="5000000" description="Position x of the origin of frame &quot;jaw&quot; (at rest (0.132658, 0, 0.133275) m; its 59 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.132658" unit="m"/>
    </ScalarVariable>
    <!-- 128 -->
    <ScalarVariable name="jaw.position.y" valueReference="5000001" description="Position y of the origin of frame &quot;jaw&quot; (at rest (0.132658, 0, 0.133275) m; its 59 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- 129 -->
    <ScalarVariable name="jaw.position.z" valueReference="5000002" description="Position z of the origin of frame &quot;jaw&quot; (at rest (0.132658, 0, 0.133275) m; its 59 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.133275" unit="m"/>
    </ScalarVariable>
    <!-- 130 -->
    <ScalarVariable name="jaw.rotation.x" valueReference="5000003" description="Rotation vector x of frame &quot;jaw&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 131 -->
    <ScalarVariable name="jaw.rotation.y" valueReference="5000004" description="Rotation vector y of frame &quot;jaw&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 132 -->
    <ScalarVariable name="jaw.rotation.z" valueReference="5000005" description="Rotation vector z of frame &quot;jaw&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 133 -->
    <ScalarVariable name="jaw.force.x" valueReference="5000006" description="Force x that the tissue exerts on frame &quot;jaw&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 134 -->
    <ScalarVariable name="jaw.force.y" valueReference="5000007" description="Force y that the tissue exerts on frame &quot;jaw&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 135 -->
    <ScalarVariable name="jaw.force.z" valueReference="5000008" description="Force z that the tissue exerts on frame &quot;jaw&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 136 -->
    <ScalarVariable name="jaw.moment.x" valueReference="5000009" description="Moment x of the tissue&apos;s action on frame &quot;jaw&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 137 -->
    <ScalarVariable name="jaw.moment.y" valueReference="5000010" description="Moment y of the tissue&apos;s action on frame &quot;jaw&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 138 -->
    <ScalarVariable name="jaw.moment.z" valueReference="5000011" description="Moment z of the tissue&apos;s action on frame &quot;jaw&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 139 -->
    <ScalarVariable name="hyoid.position.x" valueReference="5000016" description="Position x of the origin of frame &quot;hyoid&quot; (at rest (0.1153852928571429, -0.00000000023214285621526006, 0.06195737749999998) m; its 56 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.1153852928571429" unit="m"/>
    </ScalarVariable>
    <!-- 140 -->
    <ScalarVariable name="hyoid.position.y" valueReference="5000017" description="Position y of the origin of frame &quot;hyoid&quot; (at rest (0.1153852928571429, -0.00000000023214285621526006, 0.06195737749999998) m; its 56 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="-2.3214285621526006e-10" unit="m"/>
    </ScalarVariable>
    <!-- 141 -->
    <ScalarVariable name="hyoid.position.z" valueReference="5000018" description="Position z of the origin of frame &quot;hyoid&quot; (at rest (0.1153852928571429, -0.00000000023214285621526006, 0.06195737749999998) m; its 56 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.06195737749999998" unit="m"/>
    </ScalarVariable>
    <!-- 142 -->
    <ScalarVariable name="hyoid.rotation.x" valueReference="5000019" description="Rotation vector x of frame &quot;hyoid&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 143 -->
    <ScalarVariable name="hyoid.rotation.y" valueReference="5000020" description="Rotation vector y of frame &quot;hyoid&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 144 -->
    <ScalarVariable name="hyoid.rotation.z" valueReference="5000021" description="Rotation vector z of frame &quot;hyoid&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 145 -->
    <ScalarVariable name="hyoid.force.x" valueReference="5000022" description="Force x that the tissue exerts on frame &quot;hyoid&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 146 -->
    <ScalarVariable name="hyoid.force.y" valueReference="5000023" description="Force y that the tissue exerts on frame &quot;hyoid&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 147 -->
    <ScalarVariable name="hyoid.force.z" valueReference="5000024" description="Force z that the tissue exerts on frame &quot;hyoid&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 148 -->
    <ScalarVariable name="hyoid.moment.x" valueReference="5000025" description="Moment x of the tissue&apos;s action on frame &quot;hyoid&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 149 -->
    <ScalarVariable name="hyoid.moment.y" valueReference="5000026" description="Moment y of the tissue&apos;s action on frame &quot;hyoid&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 150 -->
    <ScalarVariable name="hyoid.moment.z" valueReference="5000027" description="Moment z of the tissue&apos;s action on frame &quot;hyoid&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 151 -->
    <ScalarVariable name="styloid.position.x" valueReference="5000032" description="Position x of the origin of frame &quot;styloid&quot; (at rest (0.144246, 0, 0.130712) m; its 2 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.144246" unit="m"/>
    </ScalarVariable>
    <!-- 152 -->
    <ScalarVariable name="styloid.position.y" valueReference="5000033" description="Position y of the origin of frame &quot;styloid&quot; (at rest (0.144246, 0, 0.130712) m; its 2 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.0" unit="m"/>
    </ScalarVariable>
    <!-- 153 -->
    <ScalarVariable name="styloid.position.z" valueReference="5000034" description="Position z of the origin of frame &quot;styloid&quot; (at rest (0.144246, 0, 0.130712) m; its 2 attached nodes follow the frame rigidly)" causality="input" variability="continuous">
      <Real start="0.130712" unit="m"/>
    </ScalarVariable>
    <!-- 154 -->
    <ScalarVariable name="styloid.rotation.x" valueReference="5000035" description="Rotation vector x of frame &quot;styloid&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 155 -->
    <ScalarVariable name="styloid.rotation.y" valueReference="5000036" description="Rotation vector y of frame &quot;styloid&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 156 -->
    <ScalarVariable name="styloid.rotation.z" valueReference="5000037" description="Rotation vector z of frame &quot;styloid&quot; about its origin, world axes (rest 0)" causality="input" variability="continuous">
      <Real start="0.0" unit="rad"/>
    </ScalarVariable>
    <!-- 157 -->
    <ScalarVariable name="styloid.force.x" valueReference="5000038" description="Force x that the tissue exerts on frame &quot;styloid&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 158 -->
    <ScalarVariable name="styloid.force.y" valueReference="5000039" description="Force y that the tissue exerts on frame &quot;styloid&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 159 -->
    <ScalarVariable name="styloid.force.z" valueReference="5000040" description="Force z that the tissue exerts on frame &quot;styloid&quot;, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- 160 -->
    <ScalarVariable name="styloid.moment.x" valueReference="5000041" description="Moment x of the tissue&apos;s action on frame &quot;styloid&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 161 -->
    <ScalarVariable name="styloid.moment.y" valueReference="5000042" description="Moment y of the tissue&apos;s action on frame &quot;styloid&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- 162 -->
    <ScalarVariable name="styloid.moment.z" valueReference="5000043" description="Moment z of the tissue&apos;s action on frame &quot;styloid&quot; about the frame&apos;s origin at the end of the last communication step (world axes), mean over that step" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="72" dependencies=""/>
      <Unknown index="73" dependencies=""/>
      <Unknown index="74" dependencies=""/>
      <Unknown index="75" dependencies=""/>
      <Unknown index="76" dependencies=""/>
      <Unknown index="77" dependencies=""/>
      <Unknown index="78" dependencies=""/>
      <Unknown index="79" dependencies=""/>
      <Unknown index="80" dependencies=""/>
      <Unknown index="81" dependencies=""/>
      <Unknown index="82" dependencies=""/>
      <Unknown index="83" dependencies=""/>
      <Unknown index="84" dependencies=""/>
      <Unknown index="85" dependencies=""/>
      <Unknown index="86" dependencies=""/>
      <Unknown index="87" dependencies=""/>
      <Unknown index="88" dependencies=""/>
      <Unknown index="89" dependencies=""/>
      <Unknown index="90" dependencies=""/>
      <Unknown index="91" dependencies=""/>
      <Unknown index="92" dependencies=""/>
      <Unknown index="93" dependencies=""/>
      <Unknown index="94" dependencies=""/>
      <Unknown index="95" dependencies=""/>
      <Unknown index="96" dependencies=""/>
      <Unknown index="97" dependencies=""/>
      <Unknown index="98" dependencies=""/>
      <Unknown index="99" dependencies=""/>
      <Unknown index="100" dependencies=""/>
      <Unknown index="101" dependencies=""/>
      <Unknown index="102" dependencies=""/>
      <Unknown index="103" dependencies=""/>
      <Unknown index="104" dependencies=""/>
      <Unknown index="105" dependencies=""/>
      <Unknown index="106" dependencies=""/>
      <Unknown index="107" dependencies=""/>
      <Unknown index="108" dependencies=""/>
      <Unknown index="109" dependencies=""/>
      <Unknown index="110" dependencies=""/>
      <Unknown index="111" dependencies=""/>
      <Unknown index="112" dependencies=""/>
      <Unknown index="113" dependencies=""/>
      <Unknown index="114" dependencies=""/>
      <Unknown index="115" dependencies=""/>
      <Unknown index="116" dependencies=""/>
      <Unknown index="117" dependencies=""/>
      <Unknown index="118" dependencies=""/>
      <Unknown index="119" dependencies=""/>
      <Unknown index="120" dependencies=""/>
      <Unknown index="121" dependencies=""/>
      <Unknown index="122" dependencies=""/>
      <Unknown index="123" dependencies=""/>
      <Unknown index="124" dependencies=""/>
      <Unknown index="125" dependencies="19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60"/>
      <Unknown index="126" dependencies=""/>
      <Unknown index="133" dependencies=""/>
      <Unknown index="134" dependencies=""/>
      <Unknown index="135" dependencies=""/>
      <Unknown index="136" dependencies=""/>
      <Unknown index="137" dependencies=""/>
      <Unknown index="138" dependencies=""/>
      <Unknown index="145" dependencies=""/>
      <Unknown index="146" dependencies=""/>
      <Unknown index="147" dependencies=""/>
      <Unknown index="148" dependencies=""/>
      <Unknown index="149" dependencies=""/>
      <Unknown index="150" dependencies=""/>
      <Unknown index="157" dependencies=""/>
      <Unknown index="158" dependencies=""/>
      <Unknown index="159" dependencies=""/>
      <Unknown index="160" dependencies=""/>
      <Unknown index="161" dependencies=""/>
      <Unknown index="162" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="72" dependencies=""/>
      <Unknown index="73" dependencies=""/>
      <Unknown index="74" dependencies=""/>
      <Unknown index="75" dependencies=""/>
      <Unknown index="76" dependencies=""/>
      <Unknown index="77" dependencies=""/>
      <Unknown index="78" dependencies=""/>
      <Unknown index="79" dependencies=""/>
      <Unknown index="80" dependencies=""/>
      <Unknown index="81" dependencies=""/>
      <Unknown index="82" dependencies=""/>
      <Unknown index="83" dependencies=""/>
      <Unknown index="84" dependencies=""/>
      <Unknown index="85" dependencies=""/>
      <Unknown index="86" dependencies=""/>
      <Unknown index="87" dependencies=""/>
      <Unknown index="88" dependencies=""/>
      <Unknown index="89" dependencies=""/>
      <Unknown index="90" dependencies=""/>
      <Unknown index="91" dependencies=""/>
      <Unknown index="92" dependencies=""/>
      <Unknown index="93" dependencies=""/>
      <Unknown index="94" dependencies=""/>
      <Unknown index="95" dependencies=""/>
      <Unknown index="96" dependencies=""/>
      <Unknown index="97" dependencies=""/>
      <Unknown index="98" dependencies=""/>
      <Unknown index="99" dependencies=""/>
      <Unknown index="100" dependencies=""/>
      <Unknown index="101" dependencies=""/>
      <Unknown index="102" dependencies=""/>
      <Unknown index="103" dependencies=""/>
      <Unknown index="104" dependencies=""/>
      <Unknown index="105" dependencies=""/>
      <Unknown index="106" dependencies=""/>
      <Unknown index="107" dependencies=""/>
      <Unknown index="108" dependencies=""/>
      <Unknown index="109" dependencies=""/>
      <Unknown index="110" dependencies=""/>
      <Unknown index="111" dependencies=""/>
      <Unknown index="112" dependencies=""/>
      <Unknown index="113" dependencies=""/>
      <Unknown index="114" dependencies=""/>
      <Unknown index="115" dependencies=""/>
      <Unknown index="116" dependencies=""/>
      <Unknown index="117" dependencies=""/>
      <Unknown index="118" dependencies=""/>
      <Unknown index="119" dependencies=""/>
      <Unknown index="120" dependencies=""/>
      <Unknown index="121" dependencies=""/>
      <Unknown index="122" dependencies=""/>
      <Unknown index="123" dependencies=""/>
      <Unknown index="124" dependencies=""/>
      <Unknown index="125" dependencies="14 19 20 21 22 23 24 25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60"/>
      <Unknown index="126" dependencies=""/>
      <Unknown index="133" dependencies=""/>
      <Unknown index="134" dependencies=""/>
      <Unknown index="135" dependencies=""/>
      <Unknown index="136" dependencies=""/>
      <Unknown index="137" dependencies=""/>
      <Unknown index="138" dependencies=""/>
      <Unknown index="145" dependencies=""/>
      <Unknown index="146" dependencies=""/>
      <Unknown index="147" dependencies=""/>
      <Unknown index="148" dependencies=""/>
      <Unknown index="149" dependencies=""/>
      <Unknown index="150" dependencies=""/>
      <Unknown index="157" dependencies=""/>
      <Unknown index="158" dependencies=""/>
      <Unknown index="159" dependencies=""/>
      <Unknown index="160" dependencies=""/>
      <Unknown index="161" dependencies=""/>
      <Unknown index="162" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
