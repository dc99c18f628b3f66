hydroctl-flash(1)

# NAME

hydroctl-flash - write the hydro-bridge firmware to an Arduino Mega 2560

# SYNOPSIS

*hydroctl-flash* [*--port* _PORT_] [*--active-low*] [*--dry-run*]

# DESCRIPTION

Runs *avrdude*(1) with the recipe of the hydro-bridge firmware (the Mega's
stock stk500v2 bootloader over its USB port):

```
avrdude -p atmega2560 -c wiring -P PORT -b 115200 -D \\
        -U flash:w:/usr/share/hydroctl/firmware/hydro-bridge.hex:i
```

Stop *hydrod* first (*systemctl stop hydrod*): it holds the port. The Mega
resets when the port is opened and, once flashed, greets with
*! BOOT fw=hydro-bridge/...*.

# OPTIONS

*--port* _PORT_
	The Mega's serial port (default _/dev/ttyACM0_; *hydroctl ports* lists
	them).

*--active-low*
	Flash *hydro-bridge-low.hex*, for relay modules that switch on at a LOW
	input.

*--dry-run*
	Print the avrdude command instead of running it.

# FILES

_/usr/share/hydroctl/firmware/hydro-bridge.hex_, _hydro-bridge-low.hex_

# SEE ALSO

*avrdude*(1), *hydroctl*(1), *hydrod*(8)
