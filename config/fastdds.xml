<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the SAP leg graph (scripts/start_node.sh and launch_graph.sh export it as
  FASTRTPS_DEFAULT_PROFILES_FILE unless you set that variable yourself; Jazzy's Fast DDS 2.14 reads this
  name, not FASTDDS_DEFAULT_PROFILES_FILE). rmw_fastrtps starts every reader and writer from these
  default profiles and then applies the ROS QoS of the topic (reliability, durability, history, depth),
  so only what is set here changes.

  nackSupressionDuration, s: D, 50 ms instead of Fast DDS's 0. With 0, every sample a reliable writer
  sends schedules a NACK-suppression timer for each reliable reader: the writer's event thread wakes
  once per sample and scans the writer's history (1000 samples deep here) to mark the sample
  unacknowledged. At 1 kHz on several topics that was about a quarter of the plant's CPU (measured: five
  1 kHz topics to one reader, 19.3% of a core -> 14.8%; best effort 13.5%). With 50 ms the timer is
  re-armed at most every 50 ms. The cost: a reader's NACK within 50 ms of the sample is ignored, so a
  sample really lost (on this machine's shared-memory transport: only a reader's full port queue) is
  re-sent up to 50 ms later, at the next heartbeat exchange. Delivery stays reliable.

  heartbeatPeriod, s: 0.1 instead of Fast DDS's 3. A sample a reliable reader missed (its shared-memory
  port full: a recorder on a loaded machine) is re-sent only after the reader answers a heartbeat. With 3 s
  the last samples of a run were lost for good: the plant's exit waits 2 s for the acknowledgements, then
  leaves (a fresh-clone suite: the recorder of one of three lockstep graphs run at once missed the last
  135 ticks of joint_states, foot_wrench and actuator_state). With 0.1 s: a repair within 0.1-0.2 s, at
  the cost of one heartbeat per writer and reader every 0.1 s (~100 messages/s for the graph, against its
  ~7000).

  leaseDuration 5 s, leaseAnnouncement 1 s (Fast DDS: 20 s / 3 s): how long the others keep a
  participant whose process died. Until they drop it, Fast DDS's shared-memory transport, finding the dead
  reader's port unhealthy, re-opens it inside a send with a health check of 1 s, twice: every writer of the
  sending process stalls 2.0 s (seen after kill -9 at FIFO 20: in 1 of 4 runs with 20 s, stalled for 8 s
  from 10 s after the kill; with 5 s, in 1-2 of 6 runs, one stall 2-4 s after the kill). rmw_fastrtps
  installs its own SHM transport under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so its timeout cannot be
  set here. 5 s is five missed announcements: a live participant is not dropped for a busy second.
  Participants that do not read this file (a ros2 CLI of yours) keep 20 s.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="sap_leg_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>5</sec></leaseDuration>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="sap_leg_writer" is_default_profile="true">
    <times>
      <nackSupressionDuration><sec>0</sec><nanosec>50000000</nanosec></nackSupressionDuration>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
