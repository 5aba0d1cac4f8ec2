<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="TypedFMI3" instantiationToken="{5d0c1b1e-typed-fmi3-0001}"
  description="cosim test FMU: every numeric FMI 3 type, arrays, String/Enumeration parameters, resources, termination"
  generationTool="hand-written C (tests/data/typed_fmi3)">
  <CoSimulation modelIdentifier="TypedFMI3" canHandleVariableCommunicationStepSize="false"
    canGetAndSetFMUState="true" providesIntermediateUpdate="false" hasEventMode="false"/>
  <TypeDefinitions>
    <EnumerationType name="Mode"><Item name="low" value="1"/><Item name="mid" value="2"/><Item name="high" value="3"/></EnumerationType>
  </TypeDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="gain" valueReference="1" causality="parameter" variability="fixed" start="2"/>
    <Float64 name="x" valueReference="2" causality="input" start="1 2 3"><Dimension start="3"/></Float64>
    <Float64 name="y" valueReference="3" causality="output"><Dimension start="3"/></Float64>
    <Float32 name="f32_in" valueReference="4" causality="input" start="0"/>
    <Float32 name="f32_out" valueReference="5" causality="output"/>
    <Int8 name="i8_in" valueReference="6" causality="input" variability="discrete" start="0"/>
    <Int8 name="i8_out" valueReference="7" causality="output" variability="discrete"/>
    <UInt64 name="u64_in" valueReference="8" causality="input" variability="discrete" start="0"/>
    <UInt64 name="u64_out" valueReference="9" causality="output" variability="discrete"/>
    <Boolean name="flag_in" valueReference="10" causality="input" variability="discrete" start="false"/>
    <Boolean name="flag_out" valueReference="11" causality="output" variability="discrete"/>
    <Enumeration name="mode" valueReference="12" declaredType="Mode" causality="parameter" variability="fixed" start="2"/>
    <Int32 name="mode_out" valueReference="13" causality="output" variability="discrete"/>
    <String name="label" valueReference="14" causality="parameter" variability="fixed"><Start value="none"/></String>
    <Int32 name="label_len" valueReference="15" causality="output" variability="discrete"/>
    <Float64 name="stop_after" valueReference="16" causality="parameter" variability="fixed" start="1e30" unit="s"/>
    <Boolean name="resource_ok" valueReference="17" causality="output" variability="discrete"/>
    <Int32 name="counter" valueReference="18" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3" dependencies="2"/>
    <Output valueReference="5" dependencies="4"/>
    <Output valueReference="7" dependencies="6"/>
    <Output valueReference="9" dependencies="8"/>
    <Output valueReference="11" dependencies="10"/>
    <Output valueReference="13" dependencies=""/>
    <Output valueReference="15" dependencies=""/>
    <Output valueReference="17" dependencies=""/>
    <Output valueReference="18" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
