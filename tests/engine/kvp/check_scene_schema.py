#!/usr/bin/env python3
"""models/bartender/scene.json conforms to api/schemas/scene.schema.json, and
the schema rejects a few broken variants of it (so it is not vacuous)."""

import copy
import json
import os
import sys

import jsonschema

root = sys.argv[1]
with open(os.path.join(root, "api", "schemas", "scene.schema.json")) as f:
    schema = json.load(f)
jsonschema.Draft202012Validator.check_schema(schema)
validator = jsonschema.Draft202012Validator(schema)
with open(os.path.join(root, "models", "bartender", "scene.json")) as f:
    scene = json.load(f)

failures = [e.message for e in validator.iter_errors(scene)]


def broken(label, change):
    s = copy.deepcopy(scene)
    change(s)
    if validator.is_valid(s):
        failures.append("schema accepts: " + label)


broken("a position of 2 numbers", lambda s: s["objects"].__setitem__(0, dict(s["objects"][0], pose={"position": [1, 2]})))
broken("an unknown top-level field", lambda s: s.__setitem__("colour", "red"))
broken("an unknown location field", lambda s: s["locations"][0].__setitem__("size", 1))
broken("a shape with two kinds", lambda s: s["obstacles"][0]["shapes"][0].__setitem__("sphere", 1.0))
broken("a name with a space", lambda s: s["objects"][0].__setitem__("name", "bottle 0"))
broken("an object without at or pose", lambda s: s["objects"][0].pop("at"))
broken("a robot without manipulators", lambda s: s["robots"][0].__setitem__("manipulators", []))
broken("a non-boolean attribute", lambda s: s["objects"][3]["attributes"].__setitem__("isEmptyBottle", 1))
broken("a field of view of 4 rad", lambda s: s["sensors"][0].__setitem__("fov", [4.0, 1.0]))

for f in failures:
    print(f)
sys.exit(1 if failures else 0)
