hydroctl(1)

# NAME

hydroctl - control and inspect hydrod, the hydroponic rack controller

# SYNOPSIS

*hydroctl* [*-i* _NAME_ | *--socket* _PATH_] [*--timeout* _SECONDS_] _COMMAND_ [_OPTIONS_]

*hydroctl* *--version* | *-V*

# DESCRIPTION

*hydroctl* talks to *hydrod*(8) over its control socket. The user must be a
member of group *hydroctl* (or root):

```
sudo usermod -aG hydroctl "$USER"     # then log in again
```

*config check*, *ports*, *flash*, *restore* and *fis* work offline, without a daemon.

# COMMANDS

*status* [*--json*] [*--watch* [_S_]] [*--count* _N_] | *status --all* [*--json*]
	Readings with their age, pumps, control cycle, today's doses, alarms and
	the serial link's health. *--watch* refreshes every _S_ seconds. *--all*
	gives one line for every hydrod on the machine: *hydrod* and each
	*hydrod@*_NAME_ with a config in _/etc/hydroctl_ or a socket under
	_/run/hydroctl_, running or not.

*history* [*--since* _T_] [*--until* _T_] [*--kinds* _K_,...] [*--limit* _N_] [*--bucket* _SECONDS_] [*--csv* | *--json* | *--svg* _FILE_] [*--db* _FILE_ [*--config* _FILE_]]
	What happened: readings, doses, cycle steps, alarms, fills and events,
	e.g. *--since 24h --svg day.svg*. *--kinds* picks some of them (*--csv*
	takes one), *--limit* keeps the newest _N_ rows of each, *--bucket*
	averages the readings. *--db* reads a copied history database offline,
	and *--config* names the config whose band an *--svg* shades.

*dose* _PUMP_ _AMOUNT_ [*--json*]
	One manual dose inside the caps: *dose ph_down 500ms*, *dose ab_mix 5ml*.
	_PUMP_ is ph_up, ph_down, ab_mix or water.

*pause* | *resume* [*--json*]
	Stop / restart automatic dosing and filling (measuring goes on).

*alarms* [*--json*] | *alarms ack* _ID_
	List the open alarms, or acknowledge one.

*alerts* [*--json*] | *alerts test* [_CHANNEL_]
	The alert channels (last success, last error, queue length), the alerts
	sent lately and those queued; *test* sends a test notification through
	every channel, or _CHANNEL_, prints each receiver's answer and exits 1
	unless every channel accepted it.

*calibrate* *ph*|*tds* [*--point* _V_ | *--save* | *--clear* | *--show*] [*--json*]
	Probe calibration session on the daemon.

*reload* [*--json*]
	Make hydrod re-read its configuration; exit 1 with every error if the
	file is invalid (nothing changes then).

*tune reset* [_PUMP_] [*--refill*|*--bottle*]
	Forget the learned reservoir response after a refill or a new bottle.

*profile* *list* | *show* _NAME_ [*--json*] | *set* _NAME_ [*--stage* _S_] | *clear*
	Crop profiles (lettuce, kale, spinach, basil, strawberry, tomato) and
	the band they give; *set* holds one until *clear* hands the band back
	to the config's schedule. *list* and *show* work without a daemon too
	(the table is built in; EC at the default 500 scale).

*bottle* [*list*] [*--json*] | *set* _PUMP_ _ML_ | *refill* _PUMP_
	The dosing bottles: what each holds of its stated size after the doses
	sent, days left at the current use, and use per day over the last 3
	days. *set* states a bottle's size (it is full now), *refill* fills it
	again to the last size set; both clear *bottle_low_*_PUMP_ and
	*bottle_empty_*_PUMP_ and lift the latter's lockout.

*backup* _FILE_|_DIR_ [*--keep* _N_] [*--json*]
	A consistent snapshot of the running hydrod, taken while it doses on:
	the history with every saved state (calibration, learned response,
	profile, pause, lockouts, bottles), the config file and the MQTT and
	alert outboxes, in one tar archive whose _manifest.json_ gives the
	version, instance, time and each member's size and SHA-256. hydroctl
	opens _FILE_ (it must not exist) and passes it to hydrod, which writes
	into it; the archive is read back and checked before it is renamed from
	_FILE.partial_. Given a directory, the archive is
	_DIR/hydrod[@NAME]-YYYYmmddTHHMMSSZ.tar_, and *--keep* _N_ then removes all
	but the newest _N_ of them (*hydroctl-backup.timer* runs this daily).
	The default *--timeout* is 600 s here.

*restore* _FILE_ [*-i* _NAME_ | *--state-dir* _DIR_] [*--config* _FILE_] [*--json*]
	Put a backup back, with hydrod stopped (offline; refused while the
	instance's socket answers or its databases are open). Every member's
	SHA-256 and each database's *PRAGMA integrity_check* are checked before
	anything is touched: a torn, truncated, damaged or foreign archive is
	refused with the bad member named, and nothing changes. The state goes
	into _/var/lib/hydroctl/NAME_ (*-i* _NAME_), _/var/lib/hydroctl_ (neither)
	or _DIR_ (*--state-dir*, created if missing); the config into *--config*
	_FILE_, by default _/etc/hydroctl/NAME.json_ or _hydroctl.json_ (not
	written with *--state-dir* unless *--config* is given). What it replaces
	is moved to _DIR/replaced-<UTC time>_ and _FILE.replaced-<UTC time>_:
	remove them once the restored hydrod runs.

*config check* _FILE_ [*--json*]
	Validate a hydrod configuration offline; every error names its JSON path.
	It is checked as *hydrod@*_NAME_ runs it (*mqtt.device_id* defaults to
	_NAME_; the state directory and socket are printed) when *-i* _NAME_ is
	given, else when _FILE_ is _/etc/hydroctl/NAME.json_, else when
	*$HYDROCTL_INSTANCE* is _NAME_.

*ports* [*--json*]
	Serial ports with USB vendor:product ids and /dev/serial/by-id names
	(the Mega 2560 is 2341:0042), and which daemon's configuration in
	_/etc/hydroctl_ names each (*hydrod* for _hydroctl.json_, *hydrod@*_NAME_
	for _NAME.json_); configurations it cannot read, or whose port is
	absent, are listed after the ports.

*flash* [*--port* _PORT_] [*--active-low* | *--hex* _FILE_] [*--dry-run*]
	Write the hydro-bridge firmware to the Mega with *avrdude*(1), through
	its stock stk500v2 bootloader over USB:

```
avrdude -p atmega2560 -c wiring -P PORT -b 115200 -D \\
        -U flash:w:/usr/share/hydroctl/firmware/hydro-bridge.hex:i
```

	Stop the hydrod that holds the port first (*systemctl stop hydrod*).
	_PORT_ defaults to _/dev/ttyACM0_; *--active-low* writes
	_hydro-bridge-low.hex_, for relay modules that switch on at LOW; *--hex*
	another image; *--dry-run* prints the command instead. The images come
	with the *hydroctl-firmware* package.

*fis eval* *--ph* _X_ *--tds* _PPM_ [*--explain*] [*--json*] [*--config* _FILE_] | *--batch*
	The three pump active times for one reading, offline; *--explain* adds
	the degrees, rule strengths and aggregate. *--batch* reads CSV _ph,tds_
	lines on stdin and writes the three pump times.

*fis surface* [*--output* _OUT_] [*--svg* _FILE_] [*--csv* _FILE_] [*--steps* _N_] [*--config* _FILE_]
	The control surface over the pH x TDS universe, for one output (ph,
	ph_up, ph_down or ab_mix).

*fis terms* *--svg* _FILE_ [*--config* _FILE_]
	The membership functions of every variable.

*fis check* [*--config* _FILE_]
	Validate the config's *fis* section and summarise it.

*--config* _FILE_ reads the file's *fis* section; without it the built-in
default (_config/hydroctl.json_) is used.

*fis tune* *--history* _DB_ [*--config* _FILE_] [*--out* _FILE_]
	Fit the reservoir model (buffers, pH Up, pH Down and AB strength) to the
	dose cycles of a hydrod history file _DB_, then move the breakpoints of
	the FIS's pH outputs so that the plain FIS (*control.adaptive* false)
	reaches the band on that reservoir in the fewest cycles without crossing
	it, and does no worse than the FIS it replaces on any of the figures
	below. Prints the fitted reservoir and before/after figures (runs in band,
	cycles, reversals, band crossings) and, with *--out*, writes _FILE_: the
	config with the tuned *fis* section and *control.adaptive* false.
	*--config* is the config the history was recorded with (default
	_/etc/hydroctl/hydroctl.json_). Exits 1 for a missing or unreadable
	database, a bad config, or fewer than 2 pH dose cycles with a settled
	reading after them.

Each command takes *--help*; each with output takes *--json*, which prints
hydrod's reply as is (docs/socket.md).

# OPTIONS

*--socket* _PATH_
	hydrod's control socket (default *$HYDROCTL_SOCKET*, else
	_/run/hydroctl/hydrod.sock_).

*-i*, *--instance* _NAME_
	Talk to *hydrod@*_NAME_*.service*, the hydrod of one reservoir, at
	_/run/hydroctl/NAME/hydrod.sock_ (default *$HYDROCTL_INSTANCE*).

*--timeout* _S_
	Seconds to wait for a reply (default 10).

*-V*, *--version*
	Print the version and exit.

# EXIT STATUS

*0* ok; *1* hydrod refused the request or the command failed; *2* usage
error; *3* hydrod unreachable (not running, wrong socket, no permission: is
the user in group hydroctl?).

# ENVIRONMENT

*HYDROCTL_SOCKET*
	The control socket, when neither *--socket* nor *-i* is given.

*HYDROCTL_INSTANCE*
	The instance to talk to, when neither *--socket* nor *-i* is given; it
	wins over *HYDROCTL_SOCKET*.

# SEE ALSO

*hydrod*(8), *hydroctl.json*(5), *avrdude*(1)
