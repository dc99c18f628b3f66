#!/usr/bin/env python3
"""How long hydrod's loop stalls under each trigger of issue 20.

For each trigger a fresh hydrod runs on mega-sim (the real firmware in
simavr; for the MQTT flood with a private mosquitto), the trigger is applied,
and the loop's own figures are read from `status` (`loop`: how late a 50 ms
timer ran, docs/socket.md): the longest stall, p99, and wake-ups more than
100 ms late. The peer is the same daemon left alone for as long. It also
counts the firmware's FAILSAFE latches (hydrod's log) and whether hydrod
survived. Goal (issue 20): max <= 100 ms, p99 <= 20 ms under every trigger.

    tests/bench/loop_stall.py build/ci [--only NAME]

Triggers: idle (the peer), mqtt_flood (1,500 accepted set_band commands),
db_lock (another process holds BEGIN IMMEDIATE for 10 s while commands
write), slow_clients (16 clients pipelining status without reading, 10 s),
big_config (an 80 MB config, then SIGHUP).
"""
import argparse, json, os, shutil, signal, socket, sqlite3, subprocess, sys, tempfile, time

from history_load import request  # the socket client of the history benchmark


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Rig:
    def __init__(self, build, mqtt):
        self.b = build
        self.d = tempfile.mkdtemp(prefix="hydro-stall-")
        self.sock = f"{self.d}/sock"
        self.broker = None
        self.port = None
        if mqtt:
            self.port = free_port()
            conf = f"{self.d}/mosquitto.conf"
            open(conf, "w").write(f"listener {self.port} 127.0.0.1\nallow_anonymous true\n")
            self.broker = subprocess.Popen(["mosquitto", "-c", conf], stdout=subprocess.DEVNULL,
                                           stderr=subprocess.DEVNULL)
            time.sleep(0.5)
        self.sim = subprocess.Popen(
            [f"{build}/firmware-bridge/sim/mega-sim", "--elf", f"{build}/firmware-bridge/firmware/hydro-bridge.elf",
             "--pty", f"{self.d}/tty", "--no-stdin", "--ph", "6.0", "--tds-ppm", "1200"],
            stdout=open(f"{self.d}/sim.log", "w"), stderr=subprocess.STDOUT)
        self.cfg = {"state_dir": f"{self.d}/state", "socket": {"path": self.sock, "max_clients": 32},
                    "serial": {"port": f"{self.d}/tty"}, "log": {"level": "info"}}
        if mqtt:
            self.cfg["mqtt"] = {"enabled": True, "url": f"tcp://127.0.0.1:{self.port}", "device_id": "stall",
                                "commands_enabled": True, "homeassistant": {"enabled": False}}
        self.cfg_path = f"{self.d}/cfg.json"
        open(self.cfg_path, "w").write(json.dumps(self.cfg))
        self.hydrod = subprocess.Popen([f"{build}/daemon/app/hydrod", "--config", self.cfg_path],
                                       stdout=open(f"{self.d}/hydrod.log", "w"), stderr=subprocess.STDOUT)
        for _ in range(300):
            try:
                if request(self.sock, {"cmd": "status"})["result"]["link"]["up"]:
                    break
            except (OSError, RuntimeError, KeyError, json.JSONDecodeError):
                pass
            time.sleep(0.1)
        else:
            raise RuntimeError("hydrod did not come up: " + open(f"{self.d}/hydrod.log").read()[-2000:])
        time.sleep(2)  # start-up's own work is not the trigger's

    def figures(self):
        alive = self.hydrod.poll() is None
        loop = request(self.sock, {"cmd": "status"})["result"]["loop"] if alive else {}
        log = open(f"{self.d}/hydrod.log", errors="replace").read()
        return alive, loop, log.count("firmware entered FAILSAFE") + log.count("latched when the link came up")

    def close(self):
        for p in (self.hydrod, self.sim, self.broker):
            if p and p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
        shutil.rmtree(self.d, ignore_errors=True)


def set_band(i):
    lo = 5.5 + (i % 2) * 0.1
    return {"cmd": "set_band", "ph_min": lo, "ph_max": lo + 1.0, "id": f"flood-{i}"}


def idle(rig):
    time.sleep(15)


def mqtt_flood(rig):
    lines = "".join(json.dumps(set_band(i)) + "\n" for i in range(1500))
    subprocess.run(["mosquitto_pub", "-h", "127.0.0.1", "-p", str(rig.port), "-q", "1",
                    "-t", "hydroctl/stall/cmd", "-l"], input=lines.encode(), check=True)
    time.sleep(15)


def db_lock(rig):
    db = sqlite3.connect(f"{rig.d}/state/history.sqlite", timeout=10, isolation_level=None)
    db.execute("BEGIN IMMEDIATE")
    for i in range(50):  # each writes the history (state, events)
        request(rig.sock, set_band(i))
        time.sleep(0.2)
    db.execute("COMMIT")
    db.close()
    time.sleep(5)


def slow_clients(rig):
    conns = []
    line = (json.dumps({"cmd": "status"}) + "\n").encode()
    stop = time.monotonic() + 10
    for _ in range(16):
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        s.connect(rig.sock)
        s.setblocking(False)
        conns.append(s)
    while time.monotonic() < stop:
        for s in conns:
            try:
                s.send(line * 64)
            except (BlockingIOError, OSError):
                pass
        time.sleep(0.01)
    for s in conns:
        s.close()
    time.sleep(5)


def big_config(rig):
    cfg = dict(rig.cfg)
    cfg["padding"] = "x" * (80 * 1000 * 1000)
    open(rig.cfg_path, "w").write(json.dumps(cfg))
    rig.hydrod.send_signal(signal.SIGHUP)
    time.sleep(10)


TRIGGERS = {"idle": idle, "mqtt_flood": mqtt_flood, "db_lock": db_lock, "slow_clients": slow_clients,
            "big_config": big_config}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--only")
    a = ap.parse_args()
    b = os.path.abspath(a.build)
    print(f"{'trigger':14s} {'alive':5s} {'max ms':>8s} {'p99 ms':>7s} {'>100ms':>7s} {'wakes':>6s} {'FAILSAFE':>8s}")
    worst = 0
    for name, run in TRIGGERS.items():
        if a.only and name != a.only:
            continue
        rig = Rig(b, mqtt=(name == "mqtt_flood"))
        try:
            run(rig)
            alive, loop, failsafes = rig.figures()
        finally:
            rig.close()
        print(f"{name:14s} {str(alive):5s} {loop.get('max_ms', float('nan')):8.1f} {loop.get('p99_ms', float('nan')):7.0f} "
              f"{loop.get('over_100ms', -1):7d} {loop.get('samples', 0):6d} {failsafes:8d}", flush=True)
        if not alive or loop.get("max_ms", 1e9) > 100 or loop.get("p99_ms", 1e9) > 20:
            worst = 1
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.1f}; {os.cpu_count()} CPUs")
    return worst


if __name__ == "__main__":
    sys.exit(main())
