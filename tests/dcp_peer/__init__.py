"""An independent DCP 1.0 peer, written from the specification alone and sharing nothing with
the bench's C library (hardware/dcp/): the PDU codec (pdu.py), the slave description
(dcpx.py), a mass-spring-damper (model.py), a minimal slave (slave.py) and a minimal master
(master.py), all over plain UDP/IPv4 sockets. tests/test_dcp_peer.py runs it against ours."""
