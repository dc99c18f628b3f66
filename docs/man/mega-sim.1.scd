mega-sim(1)

# NAME

mega-sim - the hydro-bridge firmware on a simulated Arduino Mega 2560 and reservoir

# SYNOPSIS

*mega-sim* *--elf* _FILE_ *--pty* _PATH_ [_OPTIONS_]

*mega-sim* *--version*

# DESCRIPTION

Runs the real hydro-bridge firmware ELF in simavr, wired to a simulated NFT
reservoir (pH, TDS, volume, temperature; calibrated on the paper's Table II).
The Mega's UART0 is a pseudo-terminal, symlinked at _PATH_: point *hydrod*(8)
at it (*--port* _PATH_) to try the controller without hardware:

```
mega-sim --elf /usr/share/hydroctl/sim/hydro-bridge.elf --pty /tmp/mega \\
         --ph 4.5 --tds-ppm 300 &
hydrod --config /etc/hydroctl/hydroctl.json --port /tmp/mega \\
       --state-dir /tmp/hydro-state --socket /tmp/hydro.sock
```

JSON control lines on standard input (and on *--control* _SOCKET_) read and
change the simulated plant. *mega-sim --help* lists every option: initial
state, noise, plant uptake, bottle strengths, speed.

# FILES

_/usr/share/hydroctl/sim/hydro-bridge.elf_, _hydro-bridge-low.elf_
	The firmware ELFs (active-high and active-low relays).

# SEE ALSO

*hydrod*(8), *hydroctl*(1)
