<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="counter" guid="{6f1c2a7e-0002-4000-8000-000000000002}"
  description="Counts its steps; ends the simulation itself at stop_at (conformance tests)"
  generationTool="hand-written" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="counter" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>
  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.001"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="stop_at" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="time at which it ends the simulation (negative: never)"><Real unit="s" start="-1.0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="rate" valueReference="1" causality="parameter" variability="tunable" initial="exact"><Real unit="m/s" start="1.0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="height" valueReference="2" causality="output" variability="continuous" initial="exact" description="a state output"><Real unit="m" start="0.0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="count" valueReference="0" causality="output" variability="discrete" initial="exact" description="steps taken (a state output)"><Integer start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="discard_only" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="at stop_at, refuse the step without asking to terminate"><Boolean start="false"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="odd" valueReference="1" causality="output" variability="discrete" initial="calculated"><Boolean/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="call_log" valueReference="0" causality="parameter" variability="fixed" initial="exact"><String start=""/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="6" dependencies="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
