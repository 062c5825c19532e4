#!/usr/bin/env python3
"""models/bartender/generate.py, run into a fresh folder, writes exactly the
files committed under models/bartender/ (byte for byte) and no others."""

import filecmp
import os
import subprocess
import sys
import tempfile

root = sys.argv[1]
models = os.path.join(root, "models", "bartender")
SOURCES = {"generate.py", "README.md", "domain.kvp"}  # committed files the generator does not write

failures = []
with tempfile.TemporaryDirectory() as out:
    subprocess.run([sys.executable, os.path.join(models, "generate.py"), "--out", out], check=True)
    generated = set()
    for d, _, files in os.walk(out):
        for f in files:
            generated.add(os.path.relpath(os.path.join(d, f), out))
    committed = set()
    for d, dirs, files in os.walk(models):
        dirs[:] = [x for x in dirs if x != "__pycache__"]
        for f in files:
            rel = os.path.relpath(os.path.join(d, f), models)
            if rel not in SOURCES:
                committed.add(rel)
    if not generated:
        failures.append("the generator wrote nothing")
    for rel in sorted(generated - committed):
        failures.append("generated but not committed: models/bartender/" + rel)
    for rel in sorted(committed - generated):
        failures.append("committed but not generated: models/bartender/" + rel)
    for rel in sorted(generated & committed):
        if not filecmp.cmp(os.path.join(out, rel), os.path.join(models, rel), shallow=False):
            failures.append("differs from a fresh run: models/bartender/" + rel)

for f in failures:
    print(f)
print("%d file(s) checked, %d problem(s)" % (len(generated), len(failures)))
sys.exit(1 if failures else 0)
