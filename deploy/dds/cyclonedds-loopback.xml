<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS on one machine: lo is not multicast-capable, so discovery uses unicast peers on
     127.0.0.1 with automatic participant indices (each participant gets its own port). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <!-- Cyclone's receive thread runs real-time just below the nodes' DDS threads (79) and loop
         (80): at 10 kHz, a receive thread at normal priority is starved and its socket buffer
         fills. Without the privilege Cyclone falls back to normal scheduling. -->
    <Threads>
      <Thread Name="recv"><Scheduling><Class>realtime</Class><Priority>78</Priority></Scheduling></Thread>
    </Threads>
    <!-- A larger socket buffer (as far as net.core.rmem_max allows): at 10 kHz an observer's
         receive thread at normal priority (the analyzer's) is kept off the CPU in bursts by
         the nodes' real-time threads, and the default 208 KiB holds only about 10 ms. -->
    <Internal>
      <!-- The telemetry writers keep up to telemetry.history_s (3 s, about 7 MB at N = 5 and
           10 kHz) unacknowledged for a slow or stopped analyzer; Cyclone's default watermark
           (500 kB, a quarter second) would make them wait long before that. -->
      <Watermarks><WhcHigh>8MB</WhcHigh></Watermarks>
      <SocketReceiveBufferSize max="4MB"/>
    </Internal>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
