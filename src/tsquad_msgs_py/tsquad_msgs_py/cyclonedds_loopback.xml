<?xml version="1.0" encoding="UTF-8" ?>
<!--
  tsquad default Cyclone DDS configuration: DDS traffic never leaves this machine.
  * only the loopback interface is used, multicast is off;
  * discovery is unicast to 127.0.0.1, probing participant indices 0..119
    (enough for ~100 processes on one domain);
  Used by the standalone runtime whenever CYCLONEDDS_URI is unset, and always by
  the tests and benchmarks. To open the network, point CYCLONEDDS_URI at your own
  configuration (see docs/runtime.md).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" />
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>119</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1" />
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
