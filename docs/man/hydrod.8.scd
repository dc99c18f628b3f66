hydrod(8)

# NAME

hydrod - the hydroctl hydroponic rack controller daemon

# SYNOPSIS

*hydrod* *--config* _FILE_ | *--instance* _NAME_ [*--state-dir* _DIR_] [*--socket* _PATH_] [*--port* _PATH_]

*hydrod* *--version*

# DESCRIPTION

*hydrod* keeps the pH and TDS of an NFT nutrient reservoir in band and its
volume near the set point. Every control cycle it reads the sensors through
the hydro-bridge firmware on an Arduino Mega 2560, lets a Mamdani fuzzy
controller decide how long the pH Up, pH Down and AB-mix pumps run, doses,
waits for the solution to mix and measures again. A water pump keeps the
level. Readings, doses and alarms go to an SQLite history, to MQTT (with Home
Assistant discovery) and to Blynk when configured.

Every dose obeys the per-dose and per-day caps, lockouts and sequencing of
the configuration, whether it comes from the controller, *hydroctl*(1) or a
remote command. The firmware times every pulse itself and switches all pumps
off when *hydrod* goes silent for 5 s.

*hydrod* is normally run by systemd: *hydrod.service* as user *hydroctl* with
_/etc/hydroctl/hydroctl.json_. Members of group *hydroctl* may use its control
socket, and so *hydroctl*(1). With one reservoir per Mega, *hydrod@*_NAME_*.service*
runs *hydrod --instance* _NAME_ for each.

# OPTIONS

*--config* _FILE_
	The JSON configuration, see *hydroctl.json*(5). Required unless
	*--instance* is given.

*--instance* _NAME_
	Run as instance _NAME_ (1-64 characters of A-Z a-z 0-9 _ -), one hydrod
	per reservoir: the configuration defaults to _/etc/hydroctl/NAME.json_,
	the state directory to _/var/lib/hydroctl/NAME_, the control socket to
	_/run/hydroctl/NAME/hydrod.sock_ (*hydroctl -i* _NAME_ finds it there), and
	*mqtt.device_id* to _NAME_ unless the file sets it, so instances sharing a
	broker have their own client id (*hydroctl-*_NAME_) and topics.

*--state-dir* _DIR_
	Overrides *state_dir* (history database, telemetry buffer).

*--socket* _PATH_
	Overrides *socket.path*, the control socket.

*--port* _PATH_
	Overrides *serial.port*, the Mega's serial device (or a pty).

*--version*
	Prints the version (and the git revision of a checkout build) and exits.

*--help*
	Prints the usage and exits.

# SIGNALS

*SIGHUP*
	Re-reads the configuration. An invalid file is rejected, every error is
	logged with its JSON path, and the running configuration is kept.

*SIGTERM*, *SIGINT*
	Stop every pump (STOP to the firmware), flush the history and exit.

# EXIT STATUS

*0* on a clean stop, *1* when it cannot start, *2* on a usage error, *78*
(EX_CONFIG) when the configuration is invalid; the unit does not restart on
78.

# FILES

_/etc/hydroctl/hydroctl.json_
	The configuration (mode 0640, root:hydroctl: it can hold secrets).

_/var/lib/hydroctl/_
	State. _history.sqlite_ holds the readings, doses and events, and the
	state that survives a restart: calibration, the learned reservoir
	response, pause and lockouts, the crop profile. _mqtt/_ is the MQTT
	offline buffer. _mqtt-retained.json_ lists the retained topics this
	instance has published, so that those a new device id, prefix or
	disabled discovery no longer uses are cleared at the next connect.
	*hydrod@NAME* uses _/var/lib/hydroctl/NAME/_.

_/run/hydroctl/hydrod.sock_
	The control socket (mode 0660, group hydroctl).

_/usr/share/doc/hydroctl/_
	The documentation: configuration.md, control.md, socket.md, mqtt.md, ...

# EXAMPLES

Install, configure and start on a gateway:

```
sudo apt install ./hydroctl_0.1.0_arm64.deb
hydroctl ports
sudoedit /etc/hydroctl/hydroctl.json     # serial.port
hydroctl config check /etc/hydroctl/hydroctl.json
sudo systemctl start hydrod
```

# SEE ALSO

*hydroctl*(1), *hydroctl.json*(5), *systemctl*(1), *journalctl*(1)
