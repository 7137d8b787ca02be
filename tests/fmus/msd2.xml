<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="msd2" guid="{6f1c2a7e-0005-4000-8000-000000000005}"
  description="A mass-spring-damper, the same C as the FMI 3.0 msd3 (tests/fmi3/msd_core.h)"
  generationTool="hand-written" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="msd2" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="m" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="2.0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="c" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="0.5"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Real start="8.0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="F" valueReference="3" causality="input" variability="continuous"><Real start="0.0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="x" valueReference="4" causality="output" variability="continuous" initial="exact"><Real start="0.1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="v" valueReference="5" causality="output" variability="continuous" initial="exact"><Real start="0.0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="call_log" valueReference="0" causality="parameter" variability="fixed" initial="exact"><String start=""/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
