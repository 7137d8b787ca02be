/* UDP/IPv4 helpers on POSIX sockets. */
#define _POSIX_C_SOURCE 200809L
#include "dcp_udp.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>
#include <linux/errqueue.h>

#ifndef IP_RECVERR
#define IP_RECVERR 11 /* Linux: <linux/in.h> */
#endif

int dcp_parse_ipv4(const char *text, uint32_t *ip)
{
    struct in_addr a;
    if (!text || !ip || inet_pton(AF_INET, text, &a) != 1) return -1;
    *ip = ntohl(a.s_addr);
    return 0;
}

void dcp_format_ipv4(uint32_t ip, char *out)
{
    snprintf(out, 16, "%u.%u.%u.%u", (ip >> 24) & 0xFF, (ip >> 16) & 0xFF, (ip >> 8) & 0xFF,
             ip & 0xFF);
}

static struct sockaddr_in to_sockaddr(dcp_endpoint ep)
{
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons(ep.port);
    sa.sin_addr.s_addr = htonl(ep.ip);
    return sa;
}

int dcp_udp_open(const char *ip, uint16_t port, char *err, size_t err_len)
{
    dcp_endpoint ep = {0, port};
    if (dcp_parse_ipv4(ip, &ep.ip) != 0) {
        if (err) snprintf(err, err_len, "'%s' is not an IPv4 address (expected a.b.c.d)", ip ? ip : "");
        return -1;
    }
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) {
        if (err) snprintf(err, err_len, "cannot create a UDP socket: %s", strerror(errno));
        return -1;
    }
    struct sockaddr_in sa = to_sockaddr(ep);
    if (bind(fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
        if (err) snprintf(err, err_len, "cannot listen on %s:%u (UDP): %s", ip, port, strerror(errno));
        close(fd);
        return -1;
    }
    int flags = fcntl(fd, F_GETFL, 0);
    fcntl(fd, F_SETFL, flags | O_NONBLOCK);
    return fd;
}

void dcp_udp_close(int fd)
{
    if (fd >= 0) close(fd);
}

int dcp_udp_local(int fd, dcp_endpoint *ep)
{
    struct sockaddr_in sa;
    socklen_t n = sizeof sa;
    if (getsockname(fd, (struct sockaddr *)&sa, &n) != 0) return -1;
    ep->ip = ntohl(sa.sin_addr.s_addr);
    ep->port = ntohs(sa.sin_port);
    return 0;
}

int dcp_udp_send(int fd, const uint8_t *buf, size_t len, dcp_endpoint to)
{
    struct sockaddr_in sa = to_sockaddr(to);
    ssize_t n = sendto(fd, buf, len, 0, (struct sockaddr *)&sa, sizeof sa);
    return n == (ssize_t)len ? 0 : -1;
}

int dcp_udp_report_unreachable(int fd)
{
    int on = 1;
    return setsockopt(fd, IPPROTO_IP, IP_RECVERR, &on, sizeof on);
}

/* One entry of the socket's error queue: 1 if it is an ICMP port unreachable (its datagram's
 * destination into *from), 0 if it is another error, -1 if the queue is empty. */
static int read_error_queue(int fd, dcp_endpoint *from)
{
    struct sockaddr_in dest;
    char data[1], control[512];
    struct iovec iov = {data, sizeof data};
    struct msghdr msg;
    memset(&msg, 0, sizeof msg);
    msg.msg_name = &dest;
    msg.msg_namelen = sizeof dest;
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    if (recvmsg(fd, &msg, MSG_ERRQUEUE) < 0) return -1;
    for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level != IPPROTO_IP || c->cmsg_type != IP_RECVERR) continue;
        const struct sock_extended_err *ee = (const struct sock_extended_err *)CMSG_DATA(c);
        if (ee->ee_origin == SO_EE_ORIGIN_ICMP && ee->ee_type == 3 && ee->ee_code == 3) {
            if (from) {
                from->ip = ntohl(dest.sin_addr.s_addr);
                from->port = ntohs(dest.sin_port);
            }
            return 1;
        }
    }
    return 0;
}

/* Drain the error queue; DCP_UDP_UNREACHABLE if a port unreachable was in it, else 0. */
static long take_errors(int fd, dcp_endpoint *from)
{
    long result = 0;
    int r;
    while ((r = read_error_queue(fd, from)) >= 0)
        if (r == 1) result = DCP_UDP_UNREACHABLE;
    return result;
}

long dcp_udp_recv(int fd, uint8_t *buf, size_t cap, dcp_endpoint *from, long timeout_us)
{
    for (;;) {
        struct sockaddr_in sa;
        socklen_t n = sizeof sa;
        /* MSG_TRUNC: the real length of an oversized datagram, so that it is rejected and
         * not mistaken for a shorter PDU */
        ssize_t got = recvfrom(fd, buf, cap, MSG_TRUNC, (struct sockaddr *)&sa, &n);
        if (got >= 0) {
            if (from) {
                from->ip = ntohl(sa.sin_addr.s_addr);
                from->port = ntohs(sa.sin_port);
            }
            return (long)got;
        }
        if (errno == EINTR) continue;
        if (errno != EAGAIN && errno != EWOULDBLOCK) {
            /* ICMP port unreachable of an earlier send: reported only if asked for
             * (dcp_udp_report_unreachable), else not fatal */
            if (errno == ECONNREFUSED) {
                if (take_errors(fd, from) == DCP_UDP_UNREACHABLE) return DCP_UDP_UNREACHABLE;
                continue;
            }
            return -1;
        }
        /* no extra syscall here: a port unreachable also sets the socket's error, which the
         * next recvfrom or sendto returns (ECONNREFUSED above, or the sender's errno) */
        if (timeout_us == 0) return 0;
        struct pollfd p = {fd, POLLIN, 0};
        int ms = timeout_us < 0 ? -1 : (int)((timeout_us + 999) / 1000);
        int r = poll(&p, 1, ms);
        if (r == 0) return 0;
        if (r < 0 && errno != EINTR) return -1;
        if (r > 0 && (p.revents & POLLERR) && take_errors(fd, from) == DCP_UDP_UNREACHABLE)
            return DCP_UDP_UNREACHABLE;
        timeout_us = 0; /* one wait, then read what is there */
        if (r < 0) return 0;
    }
}

int64_t dcp_now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

int64_t dcp_unix_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}
