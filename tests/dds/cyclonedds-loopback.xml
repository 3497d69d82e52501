<?xml version="1.0" encoding="UTF-8"?>
<!-- Discovery and data on the loopback only, without multicast (Linux's lo
     has none): every participant is found by unicast on 127.0.0.1, at the
     well-known ports of participant indices 0..29 of the domain. The tests
     set CYCLONEDDS_URI to this file. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>29</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
