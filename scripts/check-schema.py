#!/usr/bin/env python3
"""Validates JSON documents against one of docs/schemas/*.schema.json (JSON Schema 2020-12).

Usage: scripts/check-schema.py SCHEMA DOCUMENT...
Prints every violation with its place in the document and exits 1 if there is one; the
tests run it on what the server and the command line really wrote.
"""
import json
import sys

import jsonschema


def main() -> int:
    if len(sys.argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(sys.argv[1], encoding="utf-8") as f:
        schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    bad = 0
    for path in sys.argv[2:]:
        with open(path, encoding="utf-8") as f:
            document = json.load(f)
        for error in sorted(validator.iter_errors(document), key=lambda e: list(e.path)):
            where = "/".join(str(p) for p in error.path) or "(the document)"
            print(f"{path}: {where}: {error.message[:300]}")
            bad += 1
    if bad:
        print(f"check-schema: {bad} violation(s) of {sys.argv[1]}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
