<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on the analyzer host of a two-host deployment (192.0.2.3 here): the network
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
      <!-- Room for a long link's samples in flight: 10 kHz x 50 ms is 500 samples a reader.
           A kernel that holds packets (the NFQUEUE delay of the tests) charges them to this
           buffer, and a full one blocks the loop's write. Capped by net.core.wmem_max. -->
      <SocketSendBufferSize max="4MB"/>
      <!-- The reliable telemetry of both nodes comes in here: a 40 ms batch of every cycle from
           each, 25 batches a second (about 9 KB a batch at 1 kHz and N = 5, 90 KB at 10 kHz,
           in fragments of 1344 B), and a node whose link was down retransmits up to its 3 s of
           history in a burst. A full buffer drops fragments, whose repair costs a round of
           NACKs each. The default 1 MB is 0.2 s at 10 kHz: at least 4 MB, or the analyzer stops
           at start-up ("failed to increase socket receive buffer size to at least ..."; raise
           net.core.rmem_max, e.g. sysctl -w net.core.rmem_max=4194304). -->
      <SocketReceiveBufferSize min="4MB"/>
    </Internal>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>   <!-- unicast discovery needs fixed ports -->
      <!-- Announce every second (default 30 s), so that a host that was cut off for longer than
           the lease is found again within about a second once the link is back. -->
      <SPDPInterval>1s</SPDPInterval>
      <LeaseDuration>10s</LeaseDuration>   <!-- a peer silent this long is forgotten -->
      <Peers>
        <Peer Address="192.0.2.1"/>   <!-- the master host -->
        <Peer Address="192.0.2.2"/>   <!-- the slave host -->
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
