#!/usr/bin/python3
"""Runs `kvp plan --format json` on sample domains and validates each plan
against api/schemas/plan.schema.json with python3-jsonschema; and checks
that the paper's scene is re-ordered around sensing by default, not with
--no-reorder.

usage: check_plan_schema.py KVP_BINARY SOURCE_DIR
"""
import json
import pathlib
import subprocess
import sys

import jsonschema


def main(argv):
    kvp, src = argv[1], pathlib.Path(argv[2])
    schema = json.loads((src / "api/schemas/plan.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    cases = [
        ["models/domains/bartender-symbolic/domain.kvp", "models/domains/bartender-symbolic/p03.kvp"],
        ["models/domains/bartender-symbolic/domain.kvp", "models/domains/bartender-symbolic/p01.kvp", "--search", "best"],
    ]
    for case in cases:
        out = subprocess.run([kvp, "plan", *[str(src / c) if c.endswith(".kvp") else c for c in case],
                              "--format", "json"], capture_output=True, text=True, check=False)
        if out.returncode != 0:
            print(f"kvp plan {case} exited {out.returncode}: {out.stderr}")
            return 1
        response = json.loads(out.stdout)
        errors = list(validator.iter_errors(response["plan"]))
        for e in errors:
            print(f"{case}: {'/'.join(map(str, e.path))}: {e.message}")
        if errors:
            return 1
    # Re-ordering around sensing is the default; --no-reorder keeps the
    # search's order (the paper's scene: one park fewer on its longest branch).
    depth = {}
    for flag in ([], ["--no-reorder"]):
        out = subprocess.run([kvp, "plan", "--scene", str(src / "models/bartender/scene.json"), *flag,
                              "--no-cache", "--format", "json"], capture_output=True, text=True, check=False)
        if out.returncode != 0:
            print(f"kvp plan --scene {flag} exited {out.returncode}: {out.stderr}")
            return 1
        stats = json.loads(out.stdout)["stats"]
        depth[bool(flag)] = (stats["depth"], stats["improved"]["reordered"])
    if not (depth[False][1] > 0 and depth[True][1] == 0 and depth[False][0] < depth[True][0]):
        print(f"re-ordering: default (depth, reordered) {depth[False]}, --no-reorder {depth[True]}")
        return 1
    # And a plan that breaks the schema is caught (the check can fail).
    bad = {"root": 0, "nodes": [{"action": "a", "args": [1], "next": 0}]}
    if not list(validator.iter_errors(bad)):
        print("schema accepted a node with a non-string argument")
        return 1
    print(f"plan schema: {len(cases)} plans conform")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
