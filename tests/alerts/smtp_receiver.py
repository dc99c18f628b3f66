#!/usr/bin/env python3
"""A real SMTP server for the alerts tests (Debian's python3-aiosmtpd):
records every message (envelope, the raw data, the login used) as a JSON
line. With USER:PASSWORD it offers AUTH PLAIN/LOGIN (over plain TCP: this
is loopback) and refuses other logins with 535. Writes its port to
PORT_FILE once listening.
Usage: smtp_receiver.py PORT_FILE LOG_FILE [USER:PASSWORD]"""
import json
import warnings
import os
import signal
import socket
import sys

from aiosmtpd.controller import Controller
from aiosmtpd.smtp import AuthResult, LoginPassword

port_file, log_file = sys.argv[1:3]
login = sys.argv[3].split(":", 1) if len(sys.argv) > 3 else None


class Handler:
    async def handle_DATA(self, server, session, envelope):
        user = None
        if isinstance(session.auth_data, LoginPassword):
            user = session.auth_data.login.decode()
        with open(log_file, "a") as f:
            f.write(json.dumps({"from": envelope.mail_from, "to": envelope.rcpt_tos,
                                "data": envelope.content.decode("utf-8", "replace"),
                                "auth_user": user}) + "\n")
        return "250 OK"


def authenticator(server, session, envelope, mechanism, auth_data):
    ok = (login is not None and isinstance(auth_data, LoginPassword)
          and auth_data.login.decode() == login[0] and auth_data.password.decode() == login[1])
    # handled=False: aiosmtpd answers the failure (535) itself.
    return AuthResult(success=ok, handled=False, auth_data=auth_data if ok else None)


with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
kwargs = {}
warnings.simplefilter("ignore")
if login is not None:
    kwargs = dict(authenticator=authenticator, auth_require_tls=False, auth_required=True)
controller = Controller(Handler(), hostname="127.0.0.1", port=port, **kwargs)
controller.start()
tmp = port_file + ".tmp"
with open(tmp, "w") as f:
    f.write(str(port))
os.rename(tmp, port_file)
signal.sigwait({signal.SIGTERM, signal.SIGINT})
controller.stop()
