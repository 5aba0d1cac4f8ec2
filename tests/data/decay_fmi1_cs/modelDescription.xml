<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="DecayCS" modelIdentifier="DecayCS"
  guid="{3f0c2b8e-5a61-4d0e-9a52-7d1c6a0e2c11}" numberOfContinuousStates="1"
  numberOfEventIndicators="0" generationTool="cosim tests">
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="2" variability="parameter" causality="input"><Real unit="1/s" start="1"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="3" variability="parameter" causality="input"><Real start="1"/></ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true" canHandleEvents="true"
        canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
