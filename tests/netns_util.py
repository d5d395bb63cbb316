"""A real lossy network for the end-to-end suite: two Linux network namespaces joined by a veth
pair (10.77.0.1/24 for the vehicle, 10.77.0.2/24 for the ground station), impaired in the
kernel, with the vehicle started inside its namespace (`ip netns exec`) and pymavlink sockets
opened inside the other (setns on the creating thread, then back).

Impairment, both directions, in the kernel (no proxy in the path):
- `tc netem` (loss, duplication, reordering, delay) on each veth end when the kernel has
  sch_netem;
- otherwise (kernels without sch_netem or tc actions, e.g. the Firecracker kernel of the dev
  machine) netfilter in each namespace: `-m statistic --mode random` DROP for loss, a TEE
  clone for duplication, and CLASSIFY of a random share into a slow HTB class for delay and
  reordering (netem's fixed delay and jitter do not exist there). `Netns.impairment` says
  which was applied and the tests print it, so a report never claims what did not happen.

Every command is bounded in time; `Netns.close` removes everything it made.
"""

import ctypes
import os
import shutil
import subprocess

import pytest

VEHICLE_IP, GCS_IP = "10.77.0.1", "10.77.0.2"
CMD_TIMEOUT_S = 10.0
CLONE_NEWNET = 0x40000000
# Frames the fallback's slow HTB class (delay and reordering without netem) may hold at once.
SLOW_QUEUE = 3
_libc = ctypes.CDLL(None, use_errno=True)


def run(*args, check=True):
    """Run a command (bounded); on failure raise with its stderr."""
    r = subprocess.run(list(args), capture_output=True, text=True, timeout=CMD_TIMEOUT_S)
    if check and r.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} exited {r.returncode}: {r.stderr.strip()}")
    return r


def unavailable_reason():
    """Why namespaces cannot be made here (None if they can)."""
    for tool in ("ip", "tc", "iptables"):
        if shutil.which(tool) is None:
            return f"`{tool}` is missing (scripts/install-test-tools.sh installs it)"
    if os.geteuid() != 0:
        return "not root (network namespaces need CAP_NET_ADMIN)"
    name = f"heli-probe{os.getpid()}"
    r = run("ip", "netns", "add", name, check=False)
    if r.returncode != 0:
        return f"`ip netns add` failed: {r.stderr.strip()}"
    run("ip", "netns", "del", name, check=False)
    return None


def require_netns():
    """Fail loudly where namespaces are unavailable (never skip: a skipped test would pass)."""
    reason = unavailable_reason()
    if reason is None:
        return
    pytest.fail(f"NETEM TESTS NOT RUN: network namespaces unavailable: {reason} (the netem "
                "tests need root and iproute2 + iptables; `tests/run.sh -k 'not netem'` runs "
                "the rest)")


class Netns:
    """The namespace pair. `impair(loss=…)` sets the impairment of both directions."""

    def __init__(self):
        tag = os.getpid() % 100000
        self.vns, self.gns = f"heli-v{tag}", f"heli-g{tag}"
        self.vdev, self.gdev = f"hv{tag}", f"hg{tag}"
        self.impairment = "none"
        self.netem = None
        run("ip", "netns", "add", self.vns)
        try:
            run("ip", "netns", "add", self.gns)
            run("ip", "link", "add", self.vdev, "netns", self.vns, "type", "veth", "peer",
                "name", self.gdev, "netns", self.gns)
            for ns, dev, ip in ((self.vns, self.vdev, VEHICLE_IP), (self.gns, self.gdev, GCS_IP)):
                run("ip", "-n", ns, "addr", "add", f"{ip}/24", "dev", dev)
                run("ip", "-n", ns, "link", "set", dev, "up")
                run("ip", "-n", ns, "link", "set", "lo", "up")
        except Exception:
            self.close()
            raise

    def _sides(self):
        return ((self.vns, self.vdev, GCS_IP), (self.gns, self.gdev, VEHICLE_IP))

    def _has_netem(self):
        if self.netem is None:
            r = run("tc", "-n", self.vns, "qdisc", "add", "dev", self.vdev, "root", "netem",
                    "loss", "0%", check=False)
            self.netem = r.returncode == 0
            if self.netem:
                run("tc", "-n", self.vns, "qdisc", "del", "dev", self.vdev, "root")
        return self.netem

    def clear(self):
        """No impairment."""
        for ns, dev, _ in self._sides():
            run("tc", "-n", ns, "qdisc", "del", "dev", dev, "root", check=False)
            for table in ("filter", "mangle"):
                run("ip", "netns", "exec", ns, "iptables", "-t", table, "-F", check=False)
        self.impairment = "none"

    def impair(self, loss, duplicate=0.0, reorder=0.0, delay_ms=0, jitter_ms=0):
        """Per-direction loss (0–1) and duplication; reordering and delay where netem exists.
        loss=1.0 cuts the link."""
        self.clear()
        if self._has_netem():
            for ns, dev, _ in self._sides():
                args = ["tc", "-n", ns, "qdisc", "add", "dev", dev, "root", "netem",
                        "loss", f"{loss * 100:g}%"]
                if duplicate:
                    args += ["duplicate", f"{duplicate * 100:g}%"]
                if delay_ms:
                    args += ["delay", f"{delay_ms}ms", f"{jitter_ms}ms"]
                    if reorder:
                        args += ["reorder", f"{reorder * 100:g}%"]
                run(*args)
            self.impairment = (f"tc netem: loss {loss:.0%}, duplicate {duplicate:.0%}, delay "
                               f"{delay_ms}±{jitter_ms} ms, reorder {reorder:.0%}, each direction")
            return
        for ns, dev, peer in self._sides():
            ipt = ["ip", "netns", "exec", ns, "iptables"]
            drop = ["-j", "DROP"]
            if loss < 1.0:
                drop = ["-m", "statistic", "--mode", "random", "--probability", f"{loss}"] + drop
            run(*ipt, "-A", "OUTPUT", "-o", dev, *drop)
            if loss >= 1.0:
                continue
            if duplicate:
                run(*ipt, "-t", "mangle", "-A", "POSTROUTING", "-o", dev, "-m", "statistic",
                    "--mode", "random", "--probability", f"{duplicate}", "-j", "TEE",
                    "--gateway", peer)
            if reorder:
                # A random share of packets waits in an 8 kbit/s HTB class (a ~100-byte frame
                # needs ~0.1 s of tokens) while the rest passes at once and overtakes it: delay
                # and reordering without netem. The class queues at most SLOW_QUEUE frames (a
                # full queue drops the frame: loss), so no frame is held longer than about
                # SLOW_QUEUE × 0.1 s. Without that bound the vehicle's telemetry (76 kbit/s at
                # rest with headers, so its tenth fills the 8 kbit/s class) could pile up and be
                # held for seconds: an older PARAM_VALUE then answered a read-back 1 s after the
                # set (one CI run failed so).
                tc = ["tc", "-n", ns]
                run(*tc, "qdisc", "add", "dev", dev, "root", "handle", "1:", "htb", "default",
                    "10", "r2q", "1")
                run(*tc, "class", "add", "dev", dev, "parent", "1:", "classid", "1:10", "htb",
                    "rate", "100mbit", "quantum", "1600")
                run(*tc, "class", "add", "dev", dev, "parent", "1:", "classid", "1:20", "htb",
                    "rate", "8kbit", "ceil", "8kbit", "burst", "1b", "cburst", "1b",
                    "quantum", "1600")
                run(*tc, "qdisc", "add", "dev", dev, "parent", "1:20", "handle", "20:",
                    "pfifo", "limit", str(SLOW_QUEUE))
                run(*ipt, "-t", "mangle", "-A", "POSTROUTING", "-o", dev, "-m", "statistic",
                    "--mode", "random", "--probability", f"{reorder}", "-j", "CLASSIFY",
                    "--set-class", "1:20")
        slow = (f"{reorder:.0%} held in an 8 kbit/s HTB class of at most {SLOW_QUEUE} frames "
                f"(delayed 0-{SLOW_QUEUE * 0.1:.1f} s, overtaken: reordered; dropped when full)"
                if reorder else "no delay or reordering")
        self.impairment = (f"netfilter + HTB (kernel has no sch_netem): loss {loss:.0%}, "
                           f"duplicate {duplicate:.0%}, {slow}, each direction")

    def cut_uplink(self):
        """Drop everything the ground station sends; the vehicle's downlink stays clean."""
        self.clear()
        run("ip", "netns", "exec", self.gns, "iptables", "-A", "OUTPUT", "-o", self.gdev,
            "-j", "DROP")
        self.impairment = "uplink cut (100 % loss GCS → vehicle)"

    def drop_counts(self):
        """Packets dropped by the netfilter rules, per namespace (for reports)."""
        out = {}
        for ns, _, _ in self._sides():
            r = run("ip", "netns", "exec", ns, "iptables", "-L", "OUTPUT", "-v", "-n", "-x",
                    check=False)
            out[ns] = r.stdout
        return out

    def in_gcs_ns(self, make):
        """Call `make()` with this thread in the ground station's namespace (sockets keep the
        namespace they were made in), then return to the original one."""
        own = os.open("/proc/thread-self/ns/net", os.O_RDONLY)
        target = os.open(f"/var/run/netns/{self.gns}", os.O_RDONLY)
        try:
            if _libc.setns(target, CLONE_NEWNET) != 0:
                raise OSError(ctypes.get_errno(), "setns into the GCS namespace")
            try:
                return make()
            finally:
                if _libc.setns(own, CLONE_NEWNET) != 0:
                    raise OSError(ctypes.get_errno(), "setns back to the original namespace")
        finally:
            os.close(own)
            os.close(target)

    def exec_prefix(self):
        return ["ip", "netns", "exec", self.vns]

    def close(self):
        run("ip", "netns", "del", self.gns, check=False)
        run("ip", "netns", "del", self.vns, check=False)
