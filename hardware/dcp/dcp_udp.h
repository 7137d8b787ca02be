/* UDP/IPv4 transport of DCP (section 4.2.2): one datagram is one PDU, no framing. */
#ifndef DCP_UDP_H
#define DCP_UDP_H

#include <stddef.h>
#include <stdint.h>

#include "dcp_slave.h" /* dcp_endpoint */

/* Parse dotted-quad "a.b.c.d" into a host-order number; 0 on success, -1 if malformed. */
int dcp_parse_ipv4(const char *text, uint32_t *ip);
/* "a.b.c.d" into out (at least 16 bytes). */
void dcp_format_ipv4(uint32_t ip, char *out);

/* A non-blocking UDP socket bound to ip:port (port 0: any free port). The descriptor, or -1
 * with a one-line reason in err. */
int dcp_udp_open(const char *ip, uint16_t port, char *err, size_t err_len);
void dcp_udp_close(int fd);
/* The address a socket is bound to. */
int dcp_udp_local(int fd, dcp_endpoint *ep);
/* Send one datagram; 0, or -1 (the reason in errno). */
int dcp_udp_send(int fd, const uint8_t *buf, size_t len, dcp_endpoint to);
/* Wait up to timeout_us (0: do not wait, <0: forever) for one datagram. Its full length
 * (which may exceed cap: then only cap bytes were kept, and the caller rejects it), 0 if none
 * came, -1 on a socket error. */
long dcp_udp_recv(int fd, uint8_t *buf, size_t cap, dcp_endpoint *from, long timeout_us);
/* After dcp_udp_report_unreachable(fd), dcp_udp_recv returns DCP_UDP_UNREACHABLE with the
 * destination in *from when an earlier datagram to it came back as ICMP port unreachable: a
 * host that answers so has no process on that port (loopback and LANs; a router or a
 * firewall may stay silent instead). Without it, such errors are ignored. */
#define DCP_UDP_UNREACHABLE (-2)
int dcp_udp_report_unreachable(int fd);

/* Clocks: monotonic (for deadlines and watchdogs) and real time (Unix epoch), nanoseconds. */
int64_t dcp_now_ns(void);
int64_t dcp_unix_ns(void);

#endif
