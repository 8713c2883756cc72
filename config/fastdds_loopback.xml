<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The graph's Fast DDS profile for discovery on this machine only (LOCALHOST, the default of
  scripts/launch_graph.sh and start_node.sh): config/fastdds.xml (read it for the writer and lease
  settings, which are the same here; test/unit/test_fastdds_profiles.py holds the two files to that)
  plus the transports of rmw_fastrtps's own LOCALHOST without its shared-memory transport: UDPv4 on
  127.0.0.1 only (sockets bound to the loopback address), discovery by unicast to 127.0.0.1 (participant
  ids 0-31, as rmw's), no multicast.

  Why not rmw's LOCALHOST: under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps (Jazzy) adds a
  shared-memory (SHM) transport to every participant, whatever a profile says. Fast DDS 2.14 sends while
  holding its participant's send mutex (RTPSParticipantImpl::sendSync); SHM opens a process's port on the
  first send to it, with a health check that fails when the port's listener was idle since its watchdog
  last looked, and then sleeps port_wait_timeout (healthy_check_timeout / 3 = 333 ms) before trying
  again. So a process that joins a running graph (`sapleg topic echo`, a restarted node, a user's ros2 CLI)
  stalled every writer of the graph's processes for 1/3 s in 3 of 5 joins (measured: joint_states gaps of
  335 ms; the valve loop then zeroed the currents and the leg went limp). And after a kill -9 the dead
  reader's port stalled the senders 2 s per re-open (README notes). Over UDP a send never waits for the
  receiver: 4 of 4 joins left no gap above 10.4 ms. scripts/discovery.sh runs the graph's processes with
  this file and ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (so that rmw adds nothing) when the range is
  LOCALHOST and the user did not bring a profile of their own; tools and the user's ros2 CLI keep rmw's
  LOCALHOST and reach the graph over UDP.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>sap_leg_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="sap_leg_participant" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>sap_leg_udp_loopback</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList><locator><udpv4><address>127.0.0.1</address></udpv4></locator></metatrafficUnicastLocatorList>
        <initialPeersList><locator><udpv4><address>127.0.0.1</address></udpv4></locator></initialPeersList>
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
