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
            /* ICMP port unreachable of an earlier send surfaces here on Linux: not fatal */
            if (errno == ECONNREFUSED) continue;
            return -1;
        }
        if (timeout_us == 0) return 0;
        struct pollfd p = {fd, POLLIN, 0};
        int ms = timeout_us < 0 ? -1 : (int)((timeout_us + 999) / 1000);
        int r = poll(&p, 1, ms);
        if (r == 0) return 0;
        if (r < 0 && errno != EINTR) return -1;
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
