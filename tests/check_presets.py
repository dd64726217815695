#!/usr/bin/env python3
"""Checks that CMakePresets.json's partial presets agree with each other and with tests/CMakeLists.txt.

A build preset that builds only some test programs (sanitize-native, tsan) names them as targets; where
its test preset selects their tests by label (each test is labelled with its program), the label regex
must name the same programs, or tests would be left out unseen or fail as not built. Presets JSON cannot
share a list between the two, so this keeps them in step. Every program named must also be a test
program of tests/CMakeLists.txt.

usage: check_presets.py CMakePresets.json tests/CMakeLists.txt
Exit status 0 when they agree, 1 with one line per mismatch on stderr, 2 for bad usage.
"""

import json
import re
import sys


def label_programs(regex):
    """The programs of a label regex of the form ^(a|b|c)$ or ^a$, or None for another form."""
    m = re.fullmatch(r"\^\(?([A-Za-z0-9_|]+)\)?\$", regex)
    return set(m.group(1).split("|")) if m else None


def main(argv):
    if len(argv) != 3:
        print("usage: check_presets.py CMakePresets.json tests/CMakeLists.txt", file=sys.stderr)
        return 2
    try:
        with open(argv[1], encoding="utf-8") as f:
            presets = json.load(f)
        with open(argv[2], encoding="utf-8") as f:
            cmake = f.read()
    except (OSError, json.JSONDecodeError) as e:
        print(f"check_presets.py: {e}", file=sys.stderr)
        return 1
    programs = set(re.findall(r"^raycurve_test\((\w+)", cmake, re.MULTILINE))
    build = {p["name"]: p for p in presets.get("buildPresets", [])}
    problems = []
    checked = 0
    for test in presets.get("testPresets", []):
        regex = test.get("filter", {}).get("include", {}).get("label")
        if regex is None:
            continue
        name = test["name"]
        labelled = label_programs(regex)
        if labelled is None:
            problems.append(f"test preset {name}: label regex '{regex}' is not of the form ^(a|b|c)$")
            continue
        targets = build.get(name, {}).get("targets")
        if targets is None:
            problems.append(f"test preset {name}: no build preset of that name with targets to compare")
            continue
        checked += 1
        for p in sorted(set(targets) - labelled):
            problems.append(f"preset {name}: {p} is built but its tests are not selected by the label regex")
        for p in sorted(labelled - set(targets)):
            problems.append(f"preset {name}: the label regex selects {p}, which the build preset does not build")
        for p in sorted(labelled - programs):
            problems.append(f"preset {name}: {p} is not a test program of {argv[2]}")
    for p in problems:
        print(p, file=sys.stderr)
    if not problems and checked == 0:
        print("check_presets.py: no test preset selects its tests by label: nothing was checked", file=sys.stderr)
        return 1
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
