#!/usr/bin/env python3
"""A real HTTP receiver for the alerts tests: records every request (path,
headers, body, the status it answered, when: t_ms) as a JSON line, and answers what
MODE_FILE says at that moment: a status such as 200, 500, 429, 401, or
"hang" (never answers). Writes its port to PORT_FILE once listening.
Usage: http_receiver.py PORT_FILE LOG_FILE MODE_FILE [PORT]"""
import http.server
import json
import os
import sys
import time

port_file, log_file, mode_file = sys.argv[1:4]


class Handler(http.server.BaseHTTPRequestHandler):
    def do_POST(self):
        body = self.rfile.read(int(self.headers.get("Content-Length", "0")))
        try:
            with open(mode_file) as f:
                mode = f.read().strip() or "200"
        except FileNotFoundError:
            mode = "200"
        if mode == "hang":
            time.sleep(60)
            return
        status = int(mode)
        with open(log_file, "a") as f:
            f.write(json.dumps({"path": self.path, "headers": dict(self.headers.items()),
                                "body": body.decode("utf-8", "replace"),
                                "status": status, "t_ms": int(time.time() * 1000)}) + "\n")
        self.send_response(status)
        self.send_header("Content-Length", "0")
        self.end_headers()

    def log_message(self, *args):
        pass


port = int(sys.argv[4]) if len(sys.argv) > 4 else 0
http.server.ThreadingHTTPServer.allow_reuse_address = True
server = http.server.ThreadingHTTPServer(("127.0.0.1", port), Handler)
server.daemon_threads = True
tmp = port_file + ".tmp"
with open(tmp, "w") as f:
    f.write(str(server.server_address[1]))
os.rename(tmp, port_file)
server.serve_forever()
