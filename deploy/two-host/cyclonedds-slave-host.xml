<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on the slave host of a two-host deployment (192.0.2.2 here): the network
     interface by name and unicast discovery of the other hosts by address, so no multicast is
     needed. Replace the interface name and the documentation-range addresses with yours; the
     network-namespace test (netns.sh) uses these files as they are. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0"/>   <!-- the interface that reaches the other hosts -->
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>   <!-- true on a network that passes multicast -->
    </General>
    <Threads>
      <!-- Cyclone's receive thread below the control loop (80) and above everything else. -->
      <Thread Name="recv"><Scheduling><Class>realtime</Class><Priority>78</Priority></Scheduling></Thread>
    </Threads>
    <Internal>
      <!-- The telemetry writers keep up to telemetry.history_s (3 s, about 7 MB at N = 5 and
           10 kHz) unacknowledged for a slow or stopped analyzer; Cyclone's default watermark
           (500 kB, a quarter second) would make them wait long before that. -->
      <Watermarks><WhcHigh>8MB</WhcHigh></Watermarks>
      <!-- Room for a long link's samples in flight: 10 kHz x 50 ms is 500 samples a reader.
           A kernel that holds packets (the NFQUEUE delay of the tests) charges them to this
           buffer, and a full one blocks the loop's write. Capped by net.core.wmem_max. -->
      <SocketSendBufferSize max="4MB"/>
    </Internal>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>   <!-- unicast discovery needs fixed ports -->
      <!-- Announce every second (default 30 s), so that a host that was cut off for longer than
           the lease is found again within about a second once the link is back. -->
      <SPDPInterval>1s</SPDPInterval>
      <LeaseDuration>10s</LeaseDuration>   <!-- a peer silent this long is forgotten -->
      <Peers>
        <Peer Address="192.0.2.1"/>   <!-- the master host -->
        <Peer Address="192.0.2.3"/>   <!-- the analyzer host, if any (harmless if absent) -->
        <Peer Address="192.0.2.2"/>   <!-- this host: an analyzer running here finds the slave -->
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
