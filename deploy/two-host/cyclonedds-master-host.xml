<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on the master host of a two-host deployment: the interface by name, unicast
     discovery of the slave host (and an analyzer host) by address; no multicast needed.
     Replace the interface name and the (documentation-range) addresses with yours. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>   <!-- true on a network that passes multicast -->
    </General>
    <Threads>
      <Thread Name="recv"><Scheduling><Class>realtime</Class><Priority>78</Priority></Scheduling></Thread>
    </Threads>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <Peers>
        <Peer Address="192.0.2.2"/>   <!-- the slave host -->
        <Peer Address="192.0.2.3"/>   <!-- an analyzer host, if any -->
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
