<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="typed" guid="{6f1c2a7e-0001-4000-8000-000000000001}"
  description="A port of every FMI 2.0 type (conformance tests)" generationTool="hand-written"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="typed" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>
  <TypeDefinitions>
    <SimpleType name="Mode">
      <Enumeration>
        <Item name="off" value="1"/>
        <Item name="slow" value="2"/>
        <Item name="fast" value="3"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="0.01" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x_in" valueReference="0" causality="input" variability="continuous"><Real start="0.0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="gain" valueReference="1" causality="parameter" variability="tunable" initial="exact"><Real start="2.0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="n_in" valueReference="0" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="n_out" valueReference="1" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="mode" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="mode_in" valueReference="3" causality="input" variability="discrete"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="mode_out" valueReference="4" causality="output" variability="discrete" initial="calculated"><Enumeration declaredType="Mode"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="text_len" valueReference="5" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="b_in" valueReference="0" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="b_out" valueReference="1" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="call_log" valueReference="0" causality="parameter" variability="fixed" initial="exact"><String start=""/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="label" valueReference="1" causality="parameter" variability="fixed" initial="exact"><String start="none"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="tag" valueReference="2" causality="input" variability="discrete"><String start=""/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="1 4 10"/>
      <Unknown index="5" dependencies="4"/>
      <Unknown index="8" dependencies="7"/>
      <Unknown index="9" dependencies="14"/>
      <Unknown index="11" dependencies="10"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="1 2 4 6 10"/>
      <Unknown index="5" dependencies="4 6"/>
      <Unknown index="8" dependencies="7"/>
      <Unknown index="9" dependencies="13 14"/>
      <Unknown index="11" dependencies="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
