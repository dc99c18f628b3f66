#!/usr/bin/env python3
"""Renders Home Assistant templates with Jinja2, the engine Home Assistant
renders them with, for the HA entity tests: IN_FILE holds a JSON array of
{"template": ..., "vars": {...}}; OUT_FILE gets a JSON array of
{"out": rendered} or {"error": why}, in the same order. An undefined name
is an error (Home Assistant logs one too), not an empty string.
Usage: ha_render.py IN_FILE OUT_FILE"""
import json
import sys

import jinja2

env = jinja2.Environment(undefined=jinja2.StrictUndefined)
with open(sys.argv[1]) as f:
    jobs = json.load(f)
out = []
for job in jobs:
    try:
        out.append({"out": env.from_string(job["template"]).render(**job["vars"]).strip()})
    except Exception as e:  # the test names the template and the reason
        out.append({"error": f"{type(e).__name__}: {e}"})
with open(sys.argv[2], "w") as f:
    json.dump(out, f)
