#!/usr/bin/env python3
"""hydroctl(1) keeps up with hydroctl's parsers (issue 25): every command, and
every option each command's parser takes, is in the man page's entry for that
command; the global options are under OPTIONS. What hydroctl takes comes from
`hydroctl __complete`, which reads the same parsers the commands parse with.

usage: man_page_test.py HYDROCTL docs/man/hydroctl.1.scd"""
import re
import subprocess
import sys

hydroctl, man = sys.argv[1], sys.argv[2]
text = open(man, encoding="utf-8").read()


def complete(*words):
    out = subprocess.run([hydroctl, "__complete", *words], check=True, capture_output=True, text=True)
    return out.stdout.split()


def section(title):
    m = re.search(r"^# " + title + r"\n(.*?)(?=^# )", text, re.S | re.M)
    assert m, f"{man}: no '# {title}' section"
    return m.group(1)


# An entry: a line starting with '*' at the left margin, then its indented text.
entries = re.findall(r"^(\*.*\n(?:(?:\t.*|```.*|[^*#\n].*|)\n)*)", section("COMMANDS"), re.M)


def entry_of(*names):
    """The entries whose first line has each of `names` in bold (*fis eval*|*surface*)."""
    def bold_words(entry):
        return {w for b in re.findall(r"\*([^*]+)\*", entry.splitlines()[0]) for w in b.split()}
    return "".join(e for e in entries if set(names) <= bold_words(e))


problems = []
top = complete()
global_options = {w for w in top if w.startswith("-")}
for o in sorted(global_options - {"--help"}):
    if f"*{o}*" not in section("OPTIONS"):
        problems.append(f"global option {o} is not under OPTIONS")
commands = [w for w in top if not w.startswith("-") and w != "help"]


def check(what, entry, options):
    if not entry:
        problems.append(f"{what}: no entry under COMMANDS")
        return
    for o in sorted(set(options) - global_options - {"--help"}):
        if f"*{o}*" not in entry:
            problems.append(f"{what}: option {o} is not in its entry")


for c in commands:
    if c == "fis":
        for sub in [w for w in complete("fis") if not w.startswith("-")]:
            check(f"fis {sub}", entry_of("fis", sub), complete("fis", sub))
    else:
        check(c, entry_of(c), [w for w in complete(c) if w.startswith("-")])

for p in problems:
    print(f"{man}: {p}")
sys.exit(1 if problems else 0)
