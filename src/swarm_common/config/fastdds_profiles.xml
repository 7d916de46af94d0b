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
     recorder too late for a 2 s run, and a lockstep agent would wait for it as long). 100 ms
     bounds that; a writer sends periodic heartbeats only while a sample is unacknowledged.
     Above 100 agents mission.sh runs the nodes on a copy of this file with 1 s instead
     (swarm_mission/swarm_profile.py says why), in the run folder as fastdds_profiles.xml.

     No piggybacked heartbeats: a reliable writer whose history is full (KEEP_LAST, transient
     local: every stream writer here after its first depth samples) adds a heartbeat to every
     sample it sends (Fast DDS 2.14, StatefulWriter::send_heartbeat_piggyback_nts_), and every
     matched reader answers each with an acknowledgement: a second message each way per sample,
     with its wake-ups. Without them a reader acknowledges the periodic heartbeat above, ten a
     second at most; samples are still pushed at once, and a lost one is asked again at that
     heartbeat. It is the writer's own behaviour, no QoS a reader matches against (a foreign
     tool's readers and writers match as before). Measured on the paper mission, 30 s, two
     interleaved pairs: stepping 7.6-8.6 s against 10.3-10.4 s, the world's CPU 3.7-4.3 s
     against 5.4 (docs/performance.md, the floor table).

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
      <qos>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
