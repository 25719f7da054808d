<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS for a link that drops packets (marine_dp, README "Across hosts").
  Point FASTRTPS_DEFAULT_PROFILES_FILE at this file in every process of the loop.

  A reliable stream delivers in order, so a lost sample holds back every later one until
  it is repaired, and the repair waits for the writer's next heartbeat (3 s by default):
  a lockstep loop then stalls for seconds at each loss. Here writers announce every 20 ms
  and answer a NACK at once, and readers answer a heartbeat at once.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="marine_dp_lossy_link_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>
      </heartbeatPeriod>
      <nackResponseDelay>
        <sec>0</sec>
        <nanosec>0</nanosec>
      </nackResponseDelay>
    </times>
  </data_writer>
  <data_reader profile_name="marine_dp_lossy_link_reader" is_default_profile="true">
    <times>
      <heartbeatResponseDelay>
        <sec>0</sec>
        <nanosec>0</nanosec>
      </heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
