<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for a process that talks over a network link (the headchair link relay, or a
  whole graph part started with scripts/graph.sh with a part option vision or chair): UDPv4 only, on every
  interface, no shared memory. Shared memory is left out on purpose: two participants that see
  each other as the same host (two network namespaces of one machine, or a container and its
  host) would move the data through /dev/shm, past the network, and a cut link would not cut it.
  Loaded through FASTRTPS_DEFAULT_PROFILES_FILE by scripts/graph.sh.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>headchair_udp</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="headchair_link_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>headchair_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
