<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS 0.10: the localhost scope as a vendor profile (what cobsp
     builds in code by default): loopback only, no multicast, discovery by
     unicast to 127.0.0.1 with participant indices 0..31 (as Fast DDS). -->
<CycloneDDS>
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
