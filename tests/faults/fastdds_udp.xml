<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the fault-injection rig only: UDPv4 on loopback, no shared memory.
  The rig SIGKILLs a node and restarts it alone while the others run, which Fast DDS 2.14's
  shared-memory transport does not survive reliably (eProsima/Fast-DDS#5469: a participant
  killed with -9 leaves its port behind, and a restarted one can stop receiving). A clean-clone
  suite had the restarted vision_node deaf 10 s after its restart: no frames, its calibrate
  service unanswered for 3 minutes, every later case failing. The deployed graph keeps shared
  memory (scripts/fastdds_shm.xml): graph.sh stops the whole graph when any node dies, so no
  node is ever restarted alone beside survivors of a crash. See docs/safety.md.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>headchair_udp_loopback</transport_id>
      <type>UDPv4</type>
      <!-- a 320x240 bgr8 frame is 230 kB: more than a default 208 kB socket buffer -->
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="headchair_fault_rig" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>headchair_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
