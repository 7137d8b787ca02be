"""A UDP fault relay between a DCP master and its slave, for loopback tests and real links.

    python3 -m hardware.netem --slave HOST:PORT --master HOST:PORT | --master HOST --master-pid PID
        [--listen PORT] [--slave-side-port PORT] [--bind ADDR] [--seed N]
        [--up FAULTS] [--down FAULTS] [--faults-on data|all] [--summary FILE] [--duration S]

FAULTS is a comma list, per direction (up: master -> slave, down: slave -> master):
    loss=0.1         drop each datagram with this probability
    delay=2ms        fixed extra delay
    jitter=1ms       uniform extra delay in [0, jitter] (order kept)
    spike=5ms@0.01   an extra delay of 5 ms with probability 0.01 (order kept)
    dup=0.01         send a second copy with this probability
    reorder=0.01     hold a datagram back by reorder_by (default 2ms) so later ones overtake it
    cut=5s           from 5 s after the direction's first data PDU on, drop everything
    cut=5s+2s        the same for 2 s, then the link is back
Random draws come from one generator per direction seeded by --seed, so a run is repeatable
for the same traffic. By default faults other than the cut touch only data PDUs
(DAT_input_output, DAT_parameter), so the setup and the NRT stepping survive a lossy link;
--faults-on all applies them to the control PDUs too.

The master talks to the relay's listen port; the slave sees the relay's slave-side socket as
its master, so a master must give that address as its reply (target network information)
address. The master is what the configuration says, never the first sender: --master
HOST:PORT (that endpoint only), or --master HOST --master-pid PID (a socket of process PID on
this machine, looked up in /proc once per new source port: for a master that binds an
ephemeral port, as the HIL FMU inside `cosim hil run` does; without either, PID is the
process that started the relay). Datagrams from anyone else, and
on the slave side from anyone but the slave, are dropped and counted (``foreign``, per source
kind in ``foreign_by``).

On exit (SIGTERM, SIGINT or --duration) the relay writes what it did per direction as JSON:
the totals, and the same counters per PDU kind (``data``: DAT_input_output/DAT_parameter,
``control``: everything else), each with its ``pending`` (still held back), so that for
data alone sent = forwarded + lost + cut + pending - duplicated holds exactly, also after a
cut (a cut drops control PDUs as well; they are counted under ``control``).
"""

from __future__ import annotations

import argparse
import heapq
import ipaddress
import json
import os
import random
import re
import selectors
import signal
import socket
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
#: what happened to the datagrams of one direction (totals; also per PDU kind)
COUNTERS = ["received", "forwarded", "lost", "cut", "delayed", "spiked", "duplicated",
            "reordered", "control_passed"]
KINDS = ("data", "control")


class NetemError(ValueError):
    """A bad option; one line."""


def _duration(text: str, what: str) -> float:
    m = re.fullmatch(r"([0-9]*\.?[0-9]+)(s|ms|us)", text.strip())
    if not m:
        raise NetemError(f"{what}={text!r}: expected a time like 5ms, 250us or 2s")
    return float(m.group(1)) * _UNITS[m.group(2)]


def _probability(text: str, what: str) -> float:
    try:
        p = float(text)
    except ValueError:
        raise NetemError(f"{what}={text!r}: expected a probability in [0, 1]") from None
    if not 0.0 <= p <= 1.0:
        raise NetemError(f"{what}={text!r}: expected a probability in [0, 1]")
    return p


@dataclass
class Faults:
    loss: float = 0.0
    delay: float = 0.0        # s
    jitter: float = 0.0       # s
    spike: float = 0.0        # s
    spike_p: float = 0.0
    dup: float = 0.0
    reorder: float = 0.0
    reorder_by: float = 0.002  # s
    cut: float | None = None  # s after the first data PDU
    cut_for: float | None = None  # s; None: for good

    @classmethod
    def parse(cls, text: str | None) -> "Faults":
        f = cls()
        if not text:
            return f
        for item in text.split(","):
            key, sep, value = item.strip().partition("=")
            if not sep:
                raise NetemError(f"fault {item!r}: expected KEY=VALUE")
            if key == "loss":
                f.loss = _probability(value, key)
            elif key in ("delay", "jitter", "reorder_by"):
                setattr(f, key, _duration(value, key))
            elif key == "spike":
                size, at, p = value.partition("@")
                if not at:
                    raise NetemError(f"spike={value!r}: expected SIZE@PROBABILITY, e.g. 5ms@0.01")
                f.spike, f.spike_p = _duration(size, key), _probability(p, key)
            elif key in ("dup", "reorder"):
                setattr(f, key, _probability(value, key))
            elif key == "cut":
                start, plus, length = value.partition("+")
                f.cut = _duration(start, key)
                f.cut_for = _duration(length, key) if plus else None
            else:
                raise NetemError(f"unknown fault {key!r} (loss, delay, jitter, spike, dup, "
                                 "reorder, reorder_by, cut)")
        return f


def _zeros() -> dict:
    return dict.fromkeys(COUNTERS, 0)


@dataclass
class Direction:
    name: str
    faults: Faults
    rng: random.Random
    by_kind: dict = field(default_factory=lambda: {k: _zeros() for k in KINDS})
    first_data_ns: int | None = None
    cut_at_ns: int | None = None
    last_forwarded_ns: int | None = None
    last_before_cut_ns: int | None = None
    # the same of data PDUs alone: a slave's link watchdog counts from its last input data
    last_data_forwarded_ns: int | None = None
    last_data_before_cut_ns: int | None = None
    last_send_at: float = 0.0
    # data PDUs lost or cut since the last one forwarded: the receiver sees them as no
    # sequence gap (nothing came after them), so its gaps are lost + cut - these
    lost_at_the_end: int = 0

    def count(self, kind: str, what: str, n: int = 1) -> None:
        self.by_kind[kind][what] += n

    def totals(self) -> dict:
        return {c: sum(self.by_kind[k][c] for k in KINDS) for c in COUNTERS}

    def summary(self, pending: dict[str, int]) -> dict:
        """Totals at the top (with the data ones also as data_received/data_forwarded, as
        before), the same per kind under "data" and "control", each with its pending."""
        data = self.by_kind["data"]
        return {"faults": asdict(self.faults), **self.totals(),
                "pending": sum(pending.values()),
                "data_received": data["received"], "data_forwarded": data["forwarded"],
                **{k: {**self.by_kind[k], "pending": pending[k]} for k in KINDS},
                "data_lost_after_last_forwarded": self.lost_at_the_end,
                "first_data_ns": self.first_data_ns,
                "cut_at_ns": self.cut_at_ns, "last_forwarded_ns": self.last_forwarded_ns,
                "last_forwarded_before_cut_ns": self.last_before_cut_ns,
                "last_data_forwarded_ns": self.last_data_forwarded_ns,
                "last_data_forwarded_before_cut_ns": self.last_data_before_cut_ns}


def is_data(datagram: bytes) -> bool:
    return bool(datagram) and datagram[0] >= 0xF0


def kind_of(datagram: bytes) -> str:
    return "data" if is_data(datagram) else "control"


def _proc_udp_inode(host: str, port: int) -> int | None:
    """The inode of the IPv4 UDP socket bound to host:port on this machine (/proc/net/udp),
    or of one bound to 0.0.0.0:port; None if there is none."""
    want_port = f"{port:04X}"
    want_ip = socket.inet_aton(host)[::-1].hex().upper()  # /proc prints it little-endian
    try:
        lines = Path("/proc/net/udp").read_text().splitlines()[1:]
    except OSError:
        return None
    found = None
    for line in lines:
        f = line.split()
        ip, _, p = f[1].partition(":")
        if p == want_port and ip in (want_ip, "00000000"):
            found = int(f[9])
            if ip == want_ip:
                break
    return found


def socket_owned_by(pid: int, host: str, port: int) -> bool:
    """Whether process pid holds the UDP socket bound to host:port (its /proc/PID/fd)."""
    inode = _proc_udp_inode(host, port)
    if inode is None:
        return False
    target = f"socket:[{inode}]"
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return False
    for fd in fds:
        try:
            if os.readlink(f"/proc/{pid}/fd/{fd}") == target:
                return True
        except OSError:
            continue
    return False


class Relay:
    """The relay's state: two sockets, a schedule of pending sends, counters."""

    def __init__(self, slave: tuple[str, int], *, bind: str = "127.0.0.1", listen_port: int = 0,
                 slave_side_port: int = 0, master_host: str = "127.0.0.1",
                 master_port: int = 0, master_pid: int | None = None, up: Faults = Faults(),
                 down: Faults = Faults(), seed: int = 0, faults_on: str = "data"):
        if not master_port and master_pid is None:
            raise NetemError("the master must be configured: --master HOST:PORT, or --master "
                             "HOST --master-pid PID for a master on this machine")
        self.slave = slave
        self.master_host, self.master_port, self.master_pid = master_host, master_port, master_pid
        self.master: tuple[str, int] | None = (master_host, master_port) if master_port else None
        self._verdicts: dict[tuple, bool] = {}  # source -> is it the master (pid lookups)
        self.faults_on = faults_on
        self.a = self._socket(bind, listen_port)   # master-facing
        self.b = self._socket(bind, slave_side_port)  # slave-facing
        self.dirs = {"up": Direction("up", up, random.Random(f"{seed}:up")),
                     "down": Direction("down", down, random.Random(f"{seed}:down"))}
        self.foreign = 0
        self.foreign_by = {"master_side": dict.fromkeys(KINDS, 0),
                           "slave_side": dict.fromkeys(KINDS, 0)}
        self.schedule: list[tuple[float, int, socket.socket, bytes, tuple]] = []
        self._n = 0
        self.running = True

    @staticmethod
    def _socket(host: str, port: int) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind((host, port))
        except OSError as e:
            raise NetemError(f"cannot listen on {host}:{port} (UDP): {e.strerror}") from None
        s.setblocking(False)
        return s

    @property
    def listen_addr(self) -> tuple[str, int]:
        return self.a.getsockname()

    @property
    def slave_side_addr(self) -> tuple[str, int]:
        return self.b.getsockname()

    def _is_master(self, addr) -> bool:
        """Only the configured master: its endpoint, or a socket of its process."""
        if addr[0] != self.master_host:
            return False
        if self.master_port:
            return addr[1] == self.master_port
        verdict = self._verdicts.get(addr)
        if verdict is None:
            verdict = socket_owned_by(self.master_pid, addr[0], addr[1])
            self._verdicts[addr] = verdict
        if verdict and self.master is None:
            self.master = addr  # where the slave's datagrams go back to
        return verdict and addr == self.master

    def _drop_foreign(self, side: str, data: bytes) -> None:
        self.foreign += 1
        self.foreign_by[side][kind_of(data)] += 1

    def _enqueue(self, d: Direction, data: bytes, out: socket.socket, to) -> None:
        now = time.monotonic()
        kind = kind_of(data)
        d.count(kind, "received")
        now_ns = time.monotonic_ns()
        if kind == "data" and d.first_data_ns is None:
            d.first_data_ns = now_ns
        f = d.faults
        age = (now_ns - d.first_data_ns) * 1e-9 if d.first_data_ns is not None else None
        if f.cut is not None and age is not None and age >= f.cut and \
                (f.cut_for is None or age < f.cut + f.cut_for):
            if d.cut_at_ns is None:
                d.cut_at_ns = now_ns
                d.last_before_cut_ns = d.last_forwarded_ns
                d.last_data_before_cut_ns = d.last_data_forwarded_ns
            d.count(kind, "cut")
            d.lost_at_the_end += kind == "data"
            return
        if kind == "control" and self.faults_on == "data":
            d.count(kind, "control_passed")
            self._push(now + f.delay, out, data, to, d, keep_order=True)
            return
        if f.loss and d.rng.random() < f.loss:
            d.count(kind, "lost")
            d.lost_at_the_end += kind == "data"
            return
        delay = f.delay
        if f.jitter:
            delay += d.rng.uniform(0.0, f.jitter)
        if f.spike_p and d.rng.random() < f.spike_p:
            delay += f.spike
            d.count(kind, "spiked")
        if delay > 0:
            d.count(kind, "delayed")
        if f.reorder and d.rng.random() < f.reorder:
            d.count(kind, "reordered")
            self._push(now + delay + f.reorder_by, out, data, to, d, keep_order=False)
        else:
            self._push(now + delay, out, data, to, d, keep_order=True)
        if f.dup and d.rng.random() < f.dup:
            d.count(kind, "duplicated")
            self._push(now + delay, out, data, to, d, keep_order=True)

    def _push(self, at: float, out, data, to, d: Direction, keep_order: bool):
        if keep_order:  # jitter and spikes delay, they do not reorder
            at = max(at, d.last_send_at)
            d.last_send_at = at
        self._n += 1
        heapq.heappush(self.schedule, (at, self._n, out, data, to, d.name))

    def _send_due(self) -> None:
        now = time.monotonic()
        while self.schedule and self.schedule[0][0] <= now:
            _, _, out, data, to, name = heapq.heappop(self.schedule)
            # stamped before the send: a receiver of higher priority may take the datagram
            # (and read its clock) before this process runs again
            sent_ns = time.monotonic_ns()
            try:
                out.sendto(data, to)
            except OSError:
                continue
            d = self.dirs[name]
            kind = kind_of(data)
            d.count(kind, "forwarded")
            d.last_forwarded_ns = sent_ns
            if kind == "data":
                d.lost_at_the_end = 0
                d.last_data_forwarded_ns = d.last_forwarded_ns

    def run(self, duration: float | None = None) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.a, selectors.EVENT_READ, "a")
        sel.register(self.b, selectors.EVENT_READ, "b")
        end = time.monotonic() + duration if duration else None
        while self.running:
            now = time.monotonic()
            if end is not None and now >= end:
                break
            timeout = 0.05
            if self.schedule:
                timeout = max(0.0, min(timeout, self.schedule[0][0] - now))
            for key, _ in sel.select(timeout):
                sock = key.fileobj
                while True:
                    try:
                        data, addr = sock.recvfrom(65535)
                    except BlockingIOError:
                        break
                    except OSError:
                        break
                    if key.data == "a":
                        if not self._is_master(addr):
                            self._drop_foreign("master_side", data)
                            continue
                        self._enqueue(self.dirs["up"], data, self.b, self.slave)
                    else:
                        if addr != self.slave or self.master is None:
                            self._drop_foreign("slave_side", data)
                            continue
                        self._enqueue(self.dirs["down"], data, self.a, self.master)
            self._send_due()
        sel.close()

    def pending(self) -> dict[str, dict[str, int]]:
        """Datagrams per direction and kind still held back (delayed) and never sent."""
        out = {way: dict.fromkeys(KINDS, 0) for way in ("up", "down")}
        for *_, data, _to, name in self.schedule:
            out[name][kind_of(data)] += 1
        return out

    def summary(self) -> dict:
        pending = self.pending()
        return {"listen": list(self.listen_addr), "slave_side": list(self.slave_side_addr),
                "slave": list(self.slave), "master": list(self.master) if self.master else None,
                "master_pid": self.master_pid, "faults_on": self.faults_on,
                "foreign": self.foreign, "foreign_by": self.foreign_by,
                "up": self.dirs["up"].summary(pending["up"]),
                "down": self.dirs["down"].summary(pending["down"])}

    def close(self):
        self.a.close()
        self.b.close()


def _hostport(text: str, what: str, need_port: bool = True) -> tuple[str, int]:
    host, sep, port = text.rpartition(":") if ":" in text else (text, "", "")
    try:
        host = str(ipaddress.IPv4Address(host))
    except ValueError:
        raise NetemError(f"{what} {text!r}: expected IPv4 a.b.c.d" +
                         (":PORT" if need_port else "[:PORT]")) from None
    if need_port and not sep:
        raise NetemError(f"{what} {text!r}: the port is missing (a.b.c.d:PORT)")
    if sep and not (port.isdigit() and 0 < int(port) < 65536):
        raise NetemError(f"{what} {text!r}: the port must be 1..65535")
    return host, int(port or 0)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m hardware.netem",
                                description="UDP fault relay between a DCP master and slave")
    p.add_argument("--slave", required=True, help="HOST:PORT of the slave")
    p.add_argument("--listen", type=int, default=0, help="port the master sends to (0: any)")
    p.add_argument("--slave-side-port", type=int, default=0,
                   help="local port the slave sees as its master (0: any)")
    p.add_argument("--bind", default="127.0.0.1", help="listen address (default loopback)")
    p.add_argument("--master", help="HOST:PORT of the master (HOST alone with --master-pid; "
                   "default host 127.0.0.1)")
    p.add_argument("--master-pid", type=int, help="the master is a socket of this process on "
                   "this machine (for a master on an ephemeral port; default without a "
                   "--master port: the process that started the relay)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--up", help="faults master -> slave")
    p.add_argument("--down", help="faults slave -> master")
    p.add_argument("--faults-on", choices=["data", "all"], default="data")
    p.add_argument("--summary", type=Path, help="write the per-direction counts (JSON) here")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        slave = _hostport(args.slave, "--slave")
        bind = str(ipaddress.IPv4Address(args.bind)) if _valid_ip(args.bind) else None
        if bind is None:
            raise NetemError(f"--bind {args.bind!r}: expected an IPv4 address a.b.c.d")
        loopback = ipaddress.IPv4Address(bind).is_loopback
        if args.master is None and not loopback:
            raise NetemError(f"--bind {bind} listens on a network: name the master with "
                             "--master HOST[:PORT]")
        master = _hostport(args.master, "--master", need_port=False) if args.master \
            else ("127.0.0.1", 0)
        master_pid = args.master_pid
        if not master[1] and master_pid is None:  # a local master: the one who started us
            master_pid = os.getppid()
        if master_pid is not None and not Path(f"/proc/{master_pid}").is_dir():
            raise NetemError(f"--master-pid {master_pid}: no such process on this machine")
        relay = Relay(slave, bind=bind, listen_port=args.listen,
                      slave_side_port=args.slave_side_port, master_host=master[0],
                      master_port=master[1], master_pid=master_pid,
                      up=Faults.parse(args.up),
                      down=Faults.parse(args.down), seed=args.seed, faults_on=args.faults_on)
    except NetemError as e:
        print(f"hardware.netem: {e}", file=sys.stderr)
        return 2

    def stop(_sig, _frame):
        relay.running = False

    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    la, sa = relay.listen_addr, relay.slave_side_addr
    where = "loopback only; --bind ADDR to listen elsewhere" if loopback else "ON A NETWORK"
    who = f"{master[0]}:{master[1]}" if master[1] else f"{master[0]}, a socket of pid {master_pid}"
    print(f"netem: relaying {la[0]}:{la[1]} -> slave {slave[0]}:{slave[1]} from {sa[0]}:{sa[1]} "
          f"({where}); master {who}", flush=True)
    print(f"ready listen={la[1]} slave_side={sa[1]}", flush=True)
    try:
        relay.run(args.duration)
    finally:
        summary = relay.summary()
        relay.close()
        if args.summary:
            args.summary.parent.mkdir(parents=True, exist_ok=True)
            args.summary.write_text(json.dumps(summary, indent=1) + "\n")
    return 0


def _valid_ip(text: str) -> bool:
    try:
        ipaddress.IPv4Address(text)
        return True
    except ValueError:
        return False


if __name__ == "__main__":
    sys.exit(main())
