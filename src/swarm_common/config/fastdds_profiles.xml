<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS defaults for every node of spill-swarm (scripts/_env.sh exports this file as
     FASTRTPS_DEFAULT_PROFILES_FILE unless one is set; rmw_fastrtps applies the ROS QoS and
     ROS_AUTOMATIC_DISCOVERY_RANGE over it).

     Initial announcements: Fast DDS 2.14 sends 5 participant announcements 100 ms apart, then
     one every 3 s (its lease announcement period). A mission starts a dozen processes at once
     on two cores and their interpreters come up over about 3 s, so a late starter often misses
     an early one's burst and the pair discovers each other only at the next 3 s announcement
     (measured: agents waited 3.4 s for the spill model's field and the world's odometry). 20
     announcements 250 ms apart cover the first 5 s; later traffic is unchanged.

     Writer heartbeat period: a new writer pushes its first sample to a reader it has matched
     before that reader has matched it; the reader drops it, and gets it again only after the
     writer's next periodic heartbeat, 3 s by default (a tile writer's first beacon reached the
     recorder too late for a 2 s run, and a lockstep agent would wait for it as long). 1 s
     bounds that well inside peer_timeout (5 s). A writer sends periodic heartbeats only while
     a sample is unacknowledged, but every heartbeat a participant receives is checked against
     each of its readers and their matched writers (perf at N = 300: Fast DDS's
     proc_Submsg_Heartbeat and StatefulReader::acceptMsgFrom took 57 % of the recorder's CPU
     and 35 % of a 150-agent container's), and under load few samples are acknowledged at
     once. 100 ms made the heartbeats of 300 agents take most of both cores: N = 300 stepped at
     0.057x real time with 73 beacons waited out past peer_timeout in the first 10 s; 1 s,
     0.091x and none (docs/performance.md, "Bigger swarms").

     Reader resource limits: a reader that keeps all (the step inputs, the latched fields as
     the nodes read them) holds whatever any writer on its topic sends until the node takes it,
     and Fast DDS's default bound is 5000 samples (measured: 4940 held from a 6 s flood). Any
     process on the domain can write, so the bound is the reader's memory: 1000 samples, above
     every genuine burst (a world takes N commands per step, the recorder takes every 10 ms).
     It caps a KEEP_LAST reader's depth too: the recorder's and the player's keep 1000, the
     deepest in the project. Past it the reader refuses the sample unacknowledged and a
     reliable writer sends it again. Memory per reader is then at most 1000 times the largest
     sample sent to it (test/test_fastdds_profile.py). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="spill_swarm_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><sec>0</sec><nanosec>250000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_reader profile_name="spill_swarm_reader" is_default_profile="true">
      <topic>
        <resourceLimitsQos>
          <max_samples>1000</max_samples>
          <max_samples_per_instance>1000</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
    </data_reader>
    <data_writer profile_name="spill_swarm_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>1</sec><nanosec>0</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
