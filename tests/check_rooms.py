#!/usr/bin/env python3
"""The engine's rooms keep their arrows (issue 20): the kernel library references no TOML, HDF5,
VTK or CGAL symbol, and each room's headers include only headers of its own room or of rooms
below it (kernel <- io <- specimen <- cases)."""
import re, subprocess, sys
from pathlib import Path

src = Path(sys.argv[1])
kernel_lib = sys.argv[2]
failures = []

# 1. symbols: every undefined or defined symbol of the kernel archive, demangled
nm = subprocess.run(["nm", "-C", kernel_lib], capture_output=True, text=True, check=True).stdout
foreign = re.compile(r"\b(H5[A-Za-z]*|toml::|vtk[A-Z]|CGAL::)")
hits = sorted({line.split()[-1] for line in nm.splitlines() if foreign.search(line)})
if hits:
    failures.append(f"{kernel_lib} references other rooms' libraries: {hits[:5]}")
if "agglo::Simulation::step" not in nm:
    failures.append(f"{kernel_lib} does not define agglo::Simulation::step: is it the kernel?")

# 2. includes: a room's headers and sources name only its own and lower rooms' headers
order = ["kernel", "io", "specimen", "cases"]
owner = {}
for room in order:
    for h in (src / "engine" / room / "include" / "agglo").glob("*.hpp"):
        owner[h.name] = room
include = re.compile(r'#include\s*[<"]([^>"]+)[>"]')
third_party = {"kernel": ("toml", "hdf5", "H5", "vtk", "CGAL", "nlohmann")}
for room in order:
    allowed = set(order[: order.index(room) + 1])
    for f in sorted((src / "engine" / room).rglob("*.[ch]pp")):
        for name in include.findall(f.read_text()):
            if name.startswith("agglo/"):
                base = name[len("agglo/"):]
                if base not in owner:
                    if f.suffix == ".hpp" or room == "kernel":
                        failures.append(f"{f.relative_to(src)} includes {name}, a header of no engine room")
                elif owner[base] not in allowed:
                    failures.append(f"{f.relative_to(src)} ({room}) includes {name} of the {owner[base]} room")
            elif any(name.startswith(p) for p in third_party.get(room, ())):
                failures.append(f"{f.relative_to(src)} ({room}) includes {name}")

for msg in failures:
    print("FAIL:", msg)
print(f"rooms: {len(owner)} headers in {len(order)} rooms checked, {len(failures)} failures")
sys.exit(1 if failures else 0)
