<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="VendorCylinder" guid="{8c4e810f-3df3-4a00-8ba2-acme00000001}"
  description="Acme Fluidtechnik cylinder with valve (cosim test FMU, third-party conventions)"
  generationTool="hand-written C (tests/data/vendor_cylinder)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="VendorCylinder" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0"/>
  <UnitDefinitions>
    <Unit name="bar"/><Unit name="mm"/><Unit name="mm/s"/><Unit name="kN"/><Unit name="%"/>
    <Unit name="l/min"/><Unit name="l"/><Unit name="N"/><Unit name="N.s/m"/><Unit name="rad/s"/><Unit name="s"/>
  </UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="valveCommand" valueReference="1" causality="input" variability="continuous" description="valve command, positive extends"><Real unit="%" start="0"/></ScalarVariable>
    <ScalarVariable name="rodPosition" valueReference="2" causality="input" variability="continuous" description="retraction from full extension"><Real unit="mm" start="400"/></ScalarVariable>
    <ScalarVariable name="rodVelocity" valueReference="3" causality="input" variability="continuous" description="d rodPosition / dt"><Real unit="mm/s" start="0"/></ScalarVariable>
    <ScalarVariable name="rodForce" valueReference="10" causality="output" variability="continuous" initial="calculated" description="rod force, positive pulling"><Real unit="kN" nominal="150"/></ScalarVariable>
    <ScalarVariable name="pressureCap" valueReference="11" causality="output" variability="continuous" initial="calculated"><Real unit="bar"/></ScalarVariable>
    <ScalarVariable name="pressureRod" valueReference="12" causality="output" variability="continuous" initial="calculated"><Real unit="bar"/></ScalarVariable>
    <ScalarVariable name="spoolPosition" valueReference="13" causality="output" variability="continuous" initial="calculated"><Real unit="%"/></ScalarVariable>
    <ScalarVariable name="boreDiameter" valueReference="20" causality="parameter" variability="fixed"><Real unit="mm" start="125"/></ScalarVariable>
    <ScalarVariable name="rodDiameter" valueReference="21" causality="parameter" variability="fixed"><Real unit="mm" start="70"/></ScalarVariable>
    <ScalarVariable name="strokeLength" valueReference="22" causality="parameter" variability="fixed"><Real unit="mm" start="800"/></ScalarVariable>
    <ScalarVariable name="supplyPressure" valueReference="23" causality="parameter" variability="fixed"><Real unit="bar" start="210"/></ScalarVariable>
    <ScalarVariable name="tankPressure" valueReference="24" causality="parameter" variability="fixed"><Real unit="bar" start="3"/></ScalarVariable>
    <ScalarVariable name="ratedFlow" valueReference="25" causality="parameter" variability="fixed"><Real unit="l/min" start="120"/></ScalarVariable>
    <ScalarVariable name="ratedPressureDrop" valueReference="26" causality="parameter" variability="fixed"><Real unit="bar" start="35"/></ScalarVariable>
    <ScalarVariable name="oilBulkModulus" valueReference="27" causality="parameter" variability="fixed"><Real unit="bar" start="16000"/></ScalarVariable>
    <ScalarVariable name="reliefPressure" valueReference="28" causality="parameter" variability="fixed"><Real unit="bar" start="230"/></ScalarVariable>
    <ScalarVariable name="valveNaturalFrequency" valueReference="29" causality="parameter" variability="fixed"><Real unit="rad/s" start="200"/></ScalarVariable>
    <ScalarVariable name="valveDamping" valueReference="30" causality="parameter" variability="fixed"><Real start="0.8"/></ScalarVariable>
    <ScalarVariable name="deadVolumeCap" valueReference="31" causality="parameter" variability="fixed"><Real unit="l" start="0.8"/></ScalarVariable>
    <ScalarVariable name="deadVolumeRod" valueReference="32" causality="parameter" variability="fixed"><Real unit="l" start="0.8"/></ScalarVariable>
    <ScalarVariable name="coulombFriction" valueReference="33" causality="parameter" variability="fixed"><Real unit="N" start="300"/></ScalarVariable>
    <ScalarVariable name="viscousFriction" valueReference="34" causality="parameter" variability="fixed"><Real unit="N.s/m" start="2000"/></ScalarVariable>
    <ScalarVariable name="capPressureStart" valueReference="35" causality="parameter" variability="fixed"><Real unit="bar" start="20"/></ScalarVariable>
    <ScalarVariable name="rodPressureStart" valueReference="36" causality="parameter" variability="fixed"><Real unit="bar" start="20"/></ScalarVariable>
    <ScalarVariable name="faultTime" valueReference="37" causality="parameter" variability="fixed"><Real unit="s" start="1e30"/></ScalarVariable>
    <ScalarVariable name="faultMode" valueReference="40" causality="parameter" variability="fixed" description="0 none, 1 segfault, 2 hang, 3 error, 4 NaN force, 5 abort"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="stepCount" valueReference="41" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <ScalarVariable name="atEndStop" valueReference="50" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="2 3"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies="2"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/><Unknown index="5"/><Unknown index="6"/><Unknown index="7"/><Unknown index="27"/><Unknown index="28"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
