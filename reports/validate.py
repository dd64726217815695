#!/usr/bin/python3
"""Checks raycurve reports against their schema: reports/schema.json, or reports/crosscheck.schema.json for
a cross-check report (its "schema" is "raycurve-crosscheck").

usage: reports/validate.py REPORT.json [REPORT.json ...]

Prints one line per report, "ok" or the first violation with its JSON path; exit status 0 when all are
valid, 1 otherwise, 2 for bad usage. Needs python3-jsonschema (scripts/setup.sh installs it).
"""
import json
import pathlib
import sys


def validator(name="schema.json"):
    """The validator of a schema beside this script; raises ImportError without python3-jsonschema."""
    import jsonschema

    schema = json.loads((pathlib.Path(__file__).resolve().parent / name).read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def violations(v, report):
    """None for a valid report, else "N violation(s); first at PATH: MESSAGE"."""
    errors = sorted(v.iter_errors(report), key=lambda e: list(e.absolute_path))
    if not errors:
        return None
    e = errors[0]
    path = "/".join(str(p) for p in e.absolute_path) or "(top)"
    return f"{len(errors)} violation(s); first at {path}: {e.message[:300]}"


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr if len(argv) < 2 else sys.stdout)
        return 2 if len(argv) < 2 else 0
    try:
        v = validator()
        crosscheck = validator("crosscheck.schema.json")
    except ImportError:
        print("validate.py: python3-jsonschema is not installed (run scripts/setup.sh)", file=sys.stderr)
        return 1
    bad = 0
    for name in argv[1:]:
        try:
            report = json.loads(pathlib.Path(name).read_text())
        except (OSError, ValueError) as e:
            print(f"{name}: cannot read: {e}")
            bad += 1
            continue
        is_crosscheck = isinstance(report, dict) and report.get("schema") == "raycurve-crosscheck"
        problem = violations(crosscheck if is_crosscheck else v, report)
        if problem:
            print(f"{name}: {problem}")
            bad += 1
        else:
            print(f"{name}: ok")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
