<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for the headchair graph: shared memory for same-machine traffic, with
  segments large enough for 640x480 bgr8 frames (921,600 B) and a few in flight, plus UDPv4
  bound to loopback only (this machine allows loopback traffic only). Measured here: 640x480
  at 30 Hz delivered 300/300 at 4.6 ms median with either reliable or best-effort QoS.
  Loaded through FASTRTPS_DEFAULT_PROFILES_FILE by scripts/graph.sh.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>headchair_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>headchair_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="headchair_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>headchair_shm</transport_id>
        <transport_id>headchair_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
