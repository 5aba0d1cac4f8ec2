<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Decay" modelIdentifier="Decay"
  guid="{8c4e810f-3df3-4a00-8276-176fa3c9f001}" numberOfContinuousStates="1"
  numberOfEventIndicators="1" generationTool="cosim tests">
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="1" causality="internal"><Real/></ScalarVariable>
    <ScalarVariable name="k" valueReference="2" variability="parameter" causality="internal"><Real unit="1/s" start="1"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="3" variability="parameter" causality="internal"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="x_th" valueReference="4" variability="parameter" causality="internal"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="crossings" valueReference="5" variability="discrete" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="ticks" valueReference="6" variability="discrete" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>
