#!/usr/bin/env python3
"""docs/config.md says what the reader accepts (issue 20): the generated [material] block is what
`agglo keys --markdown` prints from the parameters' declarations, and the keys documented in the
tables of the case sections ([material] ... [limits]) are exactly the keys `agglo keys` lists."""
import re, subprocess, sys
from pathlib import Path

agglo, docs = sys.argv[1], Path(sys.argv[2])
text = docs.read_text()
failures = []

# 1. the generated block
m = re.search(r"<!-- begin: generated[^\n]*-->\n(.*?)<!-- end: generated -->", text, re.S)
generated = subprocess.run([agglo, "keys", "--markdown"], capture_output=True, text=True, check=True).stdout
if not m:
    failures.append("docs/config.md has no generated [material] block")
elif m.group(1) != generated:
    failures.append("the [material] block of docs/config.md differs from `agglo keys --markdown`: regenerate it")

# 2. documented keys against accepted keys
accepted = set(subprocess.run([agglo, "keys"], capture_output=True, text=True, check=True).stdout.split())
tables = {k.split(".")[0] for k in accepted}
documented, table, laws = set(), None, False
for line in text.splitlines():
    if line.startswith("| `model` | law"):  # the table of bond laws: values of `model`, not keys
        laws = True
    elif not line.strip():
        laws = False
    h = re.match(r"#{2,3} `\[([a-z_.]+)\]`", line)
    if h:
        table = h.group(1) if h.group(1).split(".")[0] in tables else None
        continue
    if line.startswith("## "):
        table = None
        continue
    row = re.match(r"\| (`[a-z_0-9]+`(?:, `[a-z_0-9]+`)*) \|", line)
    if table and row and not laws:
        for key in re.findall(r"`([a-z_0-9]+)`", row.group(1)):
            documented.add(f"{table}.{key}")
for key in sorted(accepted - documented):
    failures.append(f"accepted but not documented: {key}")
for key in sorted(documented - accepted):
    failures.append(f"documented but not accepted: {key}")

for f in failures:
    print("FAIL:", f)
print(f"config docs: {len(accepted)} accepted keys, {len(documented)} documented, {len(failures)} failures")
sys.exit(1 if failures else 0)
