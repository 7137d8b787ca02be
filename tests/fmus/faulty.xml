<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="faulty" guid="{6f1c2a7e-0003-4000-8000-000000000003}"
  description="y = u + t; fails on purpose (conformance tests)" generationTool="hand-written"
  variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="faulty" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="fail_at" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="-1.0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="0.0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="fail_status" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="3 fmi2Error, 4 fmi2Fatal"><Integer start="3"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="fail_where" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="0 fmi2DoStep, 1 fmi2ExitInitializationMode"><Integer start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="call_log" valueReference="0" causality="parameter" variability="fixed" initial="exact"><String start=""/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="2"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="2"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
