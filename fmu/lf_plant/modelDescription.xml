<?xml version="1.0" encoding="UTF-8"?>
<!-- The reference plant of the default robot (docs/fmu.md). Template: `hil fmu build` fills in the guid
     and generates lf_plant_vars.h (value references, causalities, start values) from this file. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="lf_plant"
  guid="{guid}"
  description="Line-follower plant: two DC gearmotors with gear backlash, battery, differential-drive chassis on two tyres"
  generationTool="lf-hil hil fmu build"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation
    modelIdentifier="lf_plant"
    canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false">
    <SourceFiles>
      <File name="lf_plant_model.c"/>
      <File name="lf_plant_fmi2.c"/>
      <File name="lf_plant_vars.c"/>
    </SourceFiles>
  </CoSimulation>
  <LogCategories>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.001"/>
  <ModelVariables>
    <ScalarVariable name="mass_kg" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="body mass">
      <Real start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="yaw_inertia_kgm2" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="body yaw inertia about the wheel-axis midpoint">
      <Real start="0.0012"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_inertia_kgm2" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="one wheel with its tyre">
      <Real start="8e-06"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_diameter_left_mm" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="true diameter">
      <Real start="60.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_diameter_right_mm" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="true diameter">
      <Real start="60.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_base_mm" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="true wheel base">
      <Real start="150.0"/>
    </ScalarVariable>
    <ScalarVariable name="motor.rated_voltage_v" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="rated voltage of the published figures">
      <Real start="6.0"/>
    </ScalarVariable>
    <ScalarVariable name="motor.free_speed_rpm" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="free-run speed at the wheel shaft">
      <Real start="3000.0"/>
    </ScalarVariable>
    <ScalarVariable name="motor.free_current_a" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="free-run current">
      <Real start="0.07"/>
    </ScalarVariable>
    <ScalarVariable name="motor.stall_torque_nm" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="stall torque at the wheel shaft">
      <Real start="0.0155"/>
    </ScalarVariable>
    <ScalarVariable name="motor.stall_current_a" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="stall current">
      <Real start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="motor.gear_ratio" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="gearbox ratio">
      <Real start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="motor.current_limit_a" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="driver current limit">
      <Real start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="motor.rotor_inertia_kgm2" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="rotor inertia at the motor shaft">
      <Real start="1e-07"/>
    </ScalarVariable>
    <ScalarVariable name="motor.backlash_deg" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="gear free play at the wheel">
      <Real start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery.voltage_v" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="open-circuit voltage">
      <Real start="7.4"/>
    </ScalarVariable>
    <ScalarVariable name="battery.internal_resistance_ohm" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="internal resistance">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="tyre.mu_lateral" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="lateral friction coefficient">
      <Real start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="tyre.mu_longitudinal" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="longitudinal friction coefficient">
      <Real start="0.9"/>
    </ScalarVariable>
    <ScalarVariable name="x_start_m" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="start pose: wheel-axis midpoint x">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="y_start_m" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="start pose: wheel-axis midpoint y">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="theta_start_rad" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="start pose: heading">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_angle_left_start_rad" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="start wheel angle">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_angle_right_start_rad" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="start wheel angle">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gap_left_start_rad" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="start gear gap, motor - wheel angle, within +-backlash/2">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gap_right_start_rad" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="start gear gap">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="engaged_left_start" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="start flank in contact: +1, -1, or 0 in the play (1 without backlash)">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="engaged_right_start" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="start flank in contact">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="alpha_left_start_radps2" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="start wheel acceleration of the last step">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="alpha_right_start_radps2" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="start wheel acceleration of the last step">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="duty_left" valueReference="30" causality="input" variability="continuous" description="PWM duty, -1..1 (+ forward)">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="duty_right" valueReference="31" causality="input" variability="continuous" description="PWM duty, -1..1 (+ forward)">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="x_m" valueReference="32" causality="output" variability="continuous" initial="calculated" description="wheel-axis midpoint x, world frame">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="y_m" valueReference="33" causality="output" variability="continuous" initial="calculated" description="wheel-axis midpoint y, world frame">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="theta_rad" valueReference="34" causality="output" variability="continuous" initial="calculated" description="heading, CCW from +x, not wrapped">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="v_mps" valueReference="35" causality="output" variability="continuous" initial="calculated" description="forward speed">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="omega_radps" valueReference="36" causality="output" variability="continuous" initial="calculated" description="yaw rate">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="v_lat_mps" valueReference="37" causality="output" variability="continuous" initial="calculated" description="sideways speed, + = left">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="accel_x_mps2" valueReference="38" causality="output" variability="continuous" initial="calculated" description="body-frame acceleration over the last step">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="accel_y_mps2" valueReference="39" causality="output" variability="continuous" initial="calculated" description="body-frame acceleration over the last step">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="wheel_angle_left_rad" valueReference="40" causality="output" variability="continuous" initial="calculated" description="wheel angle, + = forward">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="wheel_angle_right_rad" valueReference="41" causality="output" variability="continuous" initial="calculated" description="wheel angle, + = forward">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="motor_angle_left_rad" valueReference="42" causality="output" variability="continuous" initial="calculated" description="motor angle / gear ratio (the encoder's)">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="motor_angle_right_rad" valueReference="43" causality="output" variability="continuous" initial="calculated" description="motor angle / gear ratio">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="slip_left_mps" valueReference="44" causality="output" variability="continuous" initial="calculated" description="rim - ground speed">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="slip_right_mps" valueReference="45" causality="output" variability="continuous" initial="calculated" description="rim - ground speed">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="current_left_a" valueReference="46" causality="output" variability="continuous" initial="calculated" description="winding current">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="current_right_a" valueReference="47" causality="output" variability="continuous" initial="calculated" description="winding current">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="vbat_v" valueReference="48" causality="output" variability="continuous" initial="calculated" description="battery terminal voltage">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="gap_left_rad" valueReference="49" causality="local" variability="continuous" initial="calculated" description="gear gap">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="gap_right_rad" valueReference="50" causality="local" variability="continuous" initial="calculated" description="gear gap">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="engaged_left" valueReference="51" causality="local" variability="continuous" initial="calculated" description="flank in contact (+1, -1, 0)">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="engaged_right" valueReference="52" causality="local" variability="continuous" initial="calculated" description="flank in contact">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="alpha_left_radps2" valueReference="53" causality="local" variability="continuous" initial="calculated" description="wheel acceleration of the last step">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="alpha_right_radps2" valueReference="54" causality="local" variability="continuous" initial="calculated" description="wheel acceleration of the last step">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="brake" valueReference="0" causality="input" variability="discrete" description="terminals shorted at zero duty">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="sliding" valueReference="1" causality="output" variability="discrete" initial="calculated" description="lateral friction saturated in the last step">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
      <Unknown index="39" dependencies=""/>
      <Unknown index="40" dependencies=""/>
      <Unknown index="41" dependencies=""/>
      <Unknown index="42" dependencies=""/>
      <Unknown index="43" dependencies=""/>
      <Unknown index="44" dependencies=""/>
      <Unknown index="45" dependencies=""/>
      <Unknown index="46" dependencies=""/>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="57" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="57"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
