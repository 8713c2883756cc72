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
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="sap_leg_writer" is_default_profile="true">
    <times>
      <nackSupressionDuration><sec>0</sec><nanosec>50000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
