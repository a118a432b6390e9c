<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration of tests/interop/cyclone_peer.py (see tests/node_cyclone.rs):
     loopback only, no multicast, unicast discovery of the participant indices on 127.0.0.1 -
     fast and independent of the start order (a lo-only namespace without this takes seconds
     when Cyclone starts first). -->
<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">
  <General><Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
</Domain></CycloneDDS>
