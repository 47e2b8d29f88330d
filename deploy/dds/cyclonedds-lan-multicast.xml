<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS 0.10, CROSS-HOST: discovery by multicast on one LAN
     interface. This sends multicast on that interface: use it only on the
     robots' own network. Set COBSP_DDS_INTERFACE to the interface name
     (e.g. eth1). Not used by any test. -->
<CycloneDDS>
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface name="${COBSP_DDS_INTERFACE}"/></Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
    </Discovery>
  </Domain>
</CycloneDDS>
