#!/usr/bin/env python3
"""Every field of reports/schema.json, as docs/reports.md's field reference lists them.

The schema's objects are listed as units: the report itself, and each object of "$defs" (a chase, a
cache, a result...), which other units point to. A unit's fields are its properties with their nested
inline objects flattened: `a.b`, `a[].b` for a list of objects, `a.*.b` for a map's values.

  report_fields.py SCHEMA                 print the units and fields, one "unit<TAB>field" a line
  report_fields.py --check SCHEMA DOC     DOC's tables under "## Field reference" ("### `unit`" headings,
                                          rows "| `field` | ... |") must name exactly these, each with a
                                          description; prints what differs and exits 1 where anything does
"""
import json
import re
import sys


def units(schema):
    defs = schema.get("$defs", {})

    def ref_name(node):
        ref = node.get("$ref", "") if isinstance(node, dict) else ""
        return ref.rsplit("/", 1)[-1] if ref.startswith("#/$defs/") else None

    def is_object_def(name):
        d = defs.get(name, {})
        return isinstance(d, dict) and ("properties" in d or any("properties" in a for a in d.get("anyOf", []) + d.get("oneOf", []) if isinstance(a, dict)))

    def fields(node, prefix, out):
        if not isinstance(node, dict):
            return
        name = ref_name(node)
        if name is not None:
            if not is_object_def(name):
                fields(defs.get(name, {}), prefix, out)
            return
        for alt in node.get("anyOf", []) + node.get("oneOf", []) + node.get("allOf", []):
            fields(alt, prefix, out)
        if isinstance(node.get("items"), dict):
            fields(node["items"], prefix + "[]", out)
        if isinstance(node.get("additionalProperties"), dict):
            fields(node["additionalProperties"], prefix + ".*", out)
        for key, value in node.get("properties", {}).items():
            path = (prefix + "." if prefix else "") + key
            if path not in out:
                out.append(path)
            fields(value, path, out)

    result = {}
    root = []
    fields({k: v for k, v in schema.items() if k != "$defs"}, "", root)
    result["report"] = root
    for name, node in defs.items():
        if is_object_def(name):
            out = []
            fields(node, "", out)
            result[name] = out
    return result


def documented(doc):
    section = doc.split("\n## Field reference", 1)
    if len(section) < 2:
        return None
    body = section[1].split("\n## ", 1)[0]
    out, unit = {}, None
    for line in body.splitlines():
        m = re.match(r"^### `([^`]+)`", line)
        if m:
            unit = m.group(1)
            out.setdefault(unit, {})
            continue
        m = re.match(r"^\| `([^`]+)` \|(.*)\|\s*$", line)
        if m and unit is not None:
            out[unit][m.group(1)] = m.group(2).strip()
    return out


def main(argv):
    if len(argv) == 2:
        for unit, fs in units(json.load(open(argv[1]))).items():
            for f in fs:
                print(f"{unit}\t{f}")
        return 0
    if len(argv) != 4 or argv[1] != "--check":
        print(__doc__, file=sys.stderr)
        return 2
    want = units(json.load(open(argv[2])))
    have = documented(open(argv[3]).read())
    if have is None:
        print(f"{argv[3]}: no '## Field reference' section")
        return 1
    problems = []
    for unit, fs in want.items():
        if unit not in have:
            problems.append(f"unit {unit}: not documented")
            continue
        for f in fs:
            if f not in have[unit]:
                problems.append(f"{unit}: {f}: not documented")
            elif not have[unit][f]:
                problems.append(f"{unit}: {f}: no description")
        for f in have[unit]:
            if f not in fs:
                problems.append(f"{unit}: {f}: documented but not in the schema")
    for unit in have:
        if unit not in want:
            problems.append(f"unit {unit}: documented but not in the schema")
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
