<?xml version="1.0" encoding="UTF-8"?>
<!-- The puck_wind system for libcosim (Open Simulation Platform): `puckapp fmu examples` writes this
     file with PuckFlight.fmu and WindSource.fmu beside it. Run it with
     `cosim run OspSystemStructure.xml -d 1.2` (the puck lands at 1.158 s) or libcosimpy's CosimExecution.from_osp_config_file. -->
<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">
  <StartTime>0.0</StartTime>
  <BaseStepSize>0.001</BaseStepSize>
  <Algorithm>fixedStep</Algorithm>
  <Simulators>
    <Simulator name="wind" source="WindSource.fmu"/>
    <Simulator name="puck" source="PuckFlight.fmu">
      <InitialValues>
        <InitialValue variable="magnus"><Boolean value="true"/></InitialValue>
      </InitialValues>
    </Simulator>
  </Simulators>
  <Connections>
    <VariableConnection>
      <Variable simulator="wind" name="wind_x"/>
      <Variable simulator="puck" name="wind_x"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="wind" name="wind_y"/>
      <Variable simulator="puck" name="wind_y"/>
    </VariableConnection>
    <VariableConnection>
      <Variable simulator="wind" name="wind_z"/>
      <Variable simulator="puck" name="wind_z"/>
    </VariableConnection>
  </Connections>
</OspSystemStructure>
