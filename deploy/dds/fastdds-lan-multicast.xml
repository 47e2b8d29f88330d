<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS 2.9, CROSS-HOST: discovery by multicast on one LAN interface.
     This sends multicast on that interface: use it only on the robots' own
     network. Replace 192.0.2.10 with this host's address on that network.
     Not used by any test. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>cobsp_lan</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>192.0.2.10</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="cobsp">
      <rtps>
        <userTransports><transport_id>cobsp_lan</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
