#!/usr/bin/env python3
"""Doses missed or delayed while `hydroctl backup` copies a week of history (issue 25).

Starts mega-sim (the real firmware in simavr) and hydrod on a history
database filled with 7 days of readings at 2 s (302,400 rows, as
history_load.py), pauses automatic dosing, then sends a manual dose (AB mix,
60 ms) every 300 ms: first with nothing else going on (the peer), then while
`hydroctl backup` runs, --backups times. Each dose goes the automatic doses'
way: its record is written durably on the writer thread, then PULSE is sent,
and the reply comes once the firmware took it. Per dose it reports the
reply's round trip and, from the database, record-to-PULSE (created_ms to
sent_ms); a dose is "late" when its round trip exceeds the peer's median by
more than 100 ms, or record-to-PULSE exceeds 100 ms, and "missed" when the
reply is not ok. Also the loop's own lag (status.loop) over the backups.

    tests/bench/backup_stall.py build/ci [--backups 3] [--days 7]
"""
import argparse, json, os, sqlite3, statistics, subprocess, sys, tempfile, threading, time

from history_load import request, pct


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--backups", type=int, default=3)
    ap.add_argument("--days", type=float, default=7)
    a = ap.parse_args()
    b = os.path.abspath(a.build)
    d = tempfile.mkdtemp(prefix="hydro-backupstall-")
    sim = subprocess.Popen([f"{b}/firmware-bridge/sim/mega-sim", "--elf", f"{b}/firmware-bridge/firmware/hydro-bridge.elf",
                            "--pty", f"{d}/tty", "--no-stdin", "--ph", "6.0", "--tds-ppm", "1200"],
                           stdout=open(f"{d}/sim.log", "w"), stderr=subprocess.STDOUT)
    cfg = {"state_dir": f"{d}/state", "socket": {"path": f"{d}/sock", "max_clients": 32},
           "serial": {"port": f"{d}/tty"}, "log": {"level": "info"}, "history": {"thin_after_days": 30},
           "dosing": {"pumps": {"ab_mix": {"max_day_ms": 3600000}}}}
    open(f"{d}/cfg.json", "w").write(json.dumps(cfg))
    path = f"{d}/sock"
    hydrod = None
    try:
        def start():
            p = subprocess.Popen([f"{b}/daemon/app/hydrod", "--config", f"{d}/cfg.json"],
                                 stdout=open(f"{d}/hydrod.log", "a"), stderr=subprocess.STDOUT)
            for _ in range(300):
                try:
                    if request(path, {"cmd": "status"})["result"]["link"]["up"]:
                        return p
                except (OSError, RuntimeError, KeyError):
                    pass
                time.sleep(0.1)
            raise RuntimeError("hydrod did not come up")
        hydrod = start()  # creates the schema
        hydrod.terminate(); hydrod.wait()
        n = int(a.days * 86400 / 2)
        now_ms = int(time.time() * 1000)
        db = sqlite3.connect(f"{d}/state/history.sqlite")
        db.executemany("INSERT INTO readings (t_ms, ph, tds_ppm, temperature_c, volume_l, ph_adc, tds_adc, temp_adc, echo_us, faults) "
                       "VALUES (?, 6.0, 1200, 25, 20, 600, 400, 51, 1500, '')",
                       ((now_ms - (n - i) * 2000,) for i in range(n)))
        db.commit(); db.close()
        size_mb = os.path.getsize(f"{d}/state/history.sqlite") / 1e6
        hydrod = start()
        assert request(path, {"cmd": "pause"})["ok"]
        time.sleep(2)

        doses = []  # (phase, round trip ms, ok, dose_id, error)
        phase = ["peer"]
        stop = threading.Event()

        def dose_loop():
            while not stop.is_set():
                t = time.monotonic()
                r = request(path, {"cmd": "dose", "pump": "ab_mix", "ms": 60}, timeout=30)
                rt = (time.monotonic() - t) * 1000
                doses.append((phase[0], rt, r["ok"], r.get("result", {}).get("dose_id"), r.get("error")))
                time.sleep(max(0, 0.3 - rt / 1000))
        th = threading.Thread(target=dose_loop)
        th.start()
        time.sleep(15)
        loop_before = request(path, {"cmd": "status"})["result"]["loop"]
        backups = []
        for k in range(a.backups):
            phase[0] = "backup"
            t = time.monotonic()
            out = subprocess.run([f"{b}/daemon/hydroctl/hydroctl", "--socket", path, "backup", f"{d}/b{k}.tar", "--json"],
                                 capture_output=True, text=True)
            wall = time.monotonic() - t
            phase[0] = "between"
            if out.returncode != 0:
                print("backup failed:", out.stdout, out.stderr, file=sys.stderr)
                return 1
            r = json.loads(out.stdout)
            backups.append((r["duration_ms"], wall, r["file_bytes"], r["created_ms"]))
            time.sleep(5)
        loop_after = request(path, {"cmd": "status"})["result"]["loop"]
        stop.set(); th.join()
        hydrod.terminate(); hydrod.wait(); hydrod = None

        db = sqlite3.connect(f"{d}/state/history.sqlite")
        sent = {row[0]: (row[1], row[2]) for row in db.execute("SELECT id, created_ms, sent_ms FROM doses")}
        db.close()
        peer = [x[1] for x in doses if x[0] == "peer" and x[2]]
        base = statistics.median(peer)
        # A dose is counted for a backup when hydrod recorded it while hydrod wrote the archive.
        windows = [(c, c + dur) for dur, _, _, c in backups]
        in_backup = [x for x in doses if x[3] is not None and any(lo <= sent[x[3]][0] <= hi for lo, hi in windows)]
        refused = [x for x in doses if x[0] == "backup" and not x[2]]

        def rec_to_pulse(xs):
            return [sent[x[3]][1] - sent[x[3]][0] for x in xs if x[3] in sent and sent[x[3]][1] is not None]
        late = [x for x in in_backup if x[1] - base > 100] + \
               [x for x in in_backup if x[3] in sent and sent[x[3]][1] is not None and sent[x[3]][1] - sent[x[3]][0] > 100]
        print(f"database: {n} readings, {size_mb:.0f} MB; {len(backups)} backups; {os.cpu_count()} CPUs, "
              f"load average {os.getloadavg()[0]:.1f}")
        for dur, wall, size, _ in backups:
            print(f"  backup: hydrod {dur} ms, hydroctl (with the read-back check) {wall:.2f} s, {size / 1e6:.0f} MB")
        for name, xs in (("peer", [x for x in doses if x[0] == "peer"]), ("during backups", in_backup)):
            rts = [x[1] for x in xs if x[2]]
            rp = rec_to_pulse(xs)
            print(f"{name:15s} doses {len(xs):3d}: round trip median {statistics.median(rts):6.1f} ms, "
                  f"max {max(rts):6.1f} ms; record->PULSE median {statistics.median(rp):5.1f} ms, max {max(rp):5.1f} ms")
        print(f"doses late (> 100 ms over the peer median {base:.1f} ms, or record->PULSE > 100 ms) during backups: {len(late)}")
        print(f"doses refused while a backup ran: {len(refused)} {[x[4] for x in refused][:3]}")
        print(f"loop: before the backups {json.dumps(loop_before)}; after {json.dumps(loop_after)}")
        return 0
    finally:
        if hydrod and hydrod.poll() is None:
            hydrod.terminate(); hydrod.wait()
        sim.terminate(); sim.wait()


if __name__ == "__main__":
    sys.exit(main())
