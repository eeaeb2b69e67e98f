<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS settings of hhel's processes (hhel_msgs_py/middleware.py): not used when the user
     names a profile of their own in FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="hhel_writer" is_default_profile="true">
    <times>
      <!-- 50 ms instead of Fast DDS's 3 s: a sample a lagging reader missed (its shared-memory
           queue was full) is repaired after the next heartbeat, and a process that exits waits
           for that repair (HhelNode.flush) at most REPORT_ACK_TIMEOUT. -->
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <participant profile_name="hhel_participant" is_default_profile="true">
    <!-- A 5 s lease (announced every 1 s) instead of Fast DDS's 20 s (every 3 s): a dead
         process's endpoints leave the graph within 5 s. Until then every writer still sends to
         its readers and waits for their acknowledgements at shutdown, and the plant cannot
         tell an unsupervised dead node from a slow one; with 20 s the run ended as hung
         (hang_timeout 10 s) before the dead node's axle could fail safe. -->
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>5</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
