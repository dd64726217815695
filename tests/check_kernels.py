#!/usr/bin/env python3
"""The code compiled for AVX-512 defines nothing that another file also defines.

hierarchy_avx512.cpp is built with -mavx512f; any inline function or template instantiation it emits
besides the Avx512 kernels (a weak symbol) could be the copy the linker keeps for every caller, and would
then run AVX-512 instructions on a CPU without them, or under valgrind. Given the object file (or, with
--nm, a saved `nm -C --defined-only` listing), this prints each offending symbol and exits 1; it exits 1
too when the listing holds no Avx512 kernel at all (the wrong file).

With --localized OBJECT PREFIX it checks the x86-64-v4 render's object after objcopy instead: every symbol
it defines globally is mangled with PREFIX (its entry points), there is at least one, and no section is
left in a COMDAT group (where the linker could keep another object's copy in its place).
"""
import subprocess
import sys


def offenders(listing):
    bad, kernels = [], 0
    for line in listing.splitlines():
        parts = line.split(None, 2)
        if len(parts) < 3:
            continue
        kind, name = parts[1], parts[2]
        if kind in "WVuvw":  # weak: emitted wherever used, one copy kept
            if "isa::Avx512" in name:
                kernels += 1
            else:
                bad.append(name)
        elif kind in "T":  # strong: this file's own definitions
            if name.split("(")[0].endswith("_avx512"):
                kernels += 1
            else:
                bad.append(name)
    return bad, kernels


def localized(obj, prefix):
    symbols = subprocess.run(["readelf", "-sW", obj], check=True, capture_output=True, text=True).stdout
    sections = subprocess.run(["readelf", "-SW", obj], check=True, capture_output=True, text=True).stdout
    bad, entries = [], 0
    for line in symbols.splitlines():
        f = line.split()
        if len(f) < 8 or not f[0].endswith(":") or f[6] == "UND" or f[4] not in ("GLOBAL", "WEAK", "UNIQUE"):
            continue
        if f[7].startswith(prefix):
            entries += 1
        else:
            bad.append(f"global outside the entry points: {f[7]} ({f[4]})")
    if " GROUP " in sections:
        bad.append("a COMDAT group is left")
    if entries == 0:
        bad.append(f"no global symbol starting {prefix}")
    for b in bad:
        print(b)
    return 1 if bad else 0


def main(argv):
    if len(argv) == 4 and argv[1] == "--localized":
        return localized(argv[2], argv[3])
    if len(argv) == 3 and argv[1] == "--nm":
        with open(argv[2]) as f:
            listing = f.read()
    elif len(argv) >= 2:
        objects = [a for a in argv[1:] if "hierarchy_avx512" in a]
        if len(objects) != 1:
            print("check_kernels: no single hierarchy_avx512 object among the arguments", file=sys.stderr)
            return 1
        listing = subprocess.run(["nm", "-C", "--defined-only", objects[0]], check=True, capture_output=True,
                                 text=True).stdout
    else:
        print("usage: check_kernels.py OBJECT... | --nm LISTING", file=sys.stderr)
        return 2
    bad, kernels = offenders(listing)
    for name in bad:
        print(f"defined outside the Avx512 kernels: {name}")
    if kernels == 0:
        print("no Avx512 kernel defined: not the AVX-512 translation unit")
        return 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
