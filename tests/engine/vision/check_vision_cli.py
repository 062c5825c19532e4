#!/usr/bin/env python3
"""`kvp vision render` and `kvp vision detect` end to end: a frame rendered
from the bartender scene (bottle0 and bottle2 empty, clutter) is read back by
detect, which finds the four bottles where they stand, tells full from empty
and names them after the scene's objects; the camera file conforms to
api/schemas/camera.schema.json; bad input is exit code 2 with a message that
names what is wrong.

usage: check_vision_cli.py KVP_BINARY SOURCE_DIR WORK_DIR
"""
import json
import pathlib
import subprocess
import sys

import jsonschema


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=120)


def main(kvp, source, work):
    source, work = pathlib.Path(source), pathlib.Path(work)
    work.mkdir(parents=True, exist_ok=True)
    scene = source / "models/bartender/scene.json"
    truth = work / "truth.json"
    truth.write_text(json.dumps({"isEmptyBottle": {"bottle0": True, "bottle1": False, "bottle2": True}}))
    problems = []

    r = run(kvp, "vision", "render", "--scene", scene, "--truth", truth, "--out", work / "frame", "--clutter", "3",
            "--seed", "5")
    if r.returncode != 0:
        print(r.stdout, r.stderr)
        return 1
    camera = json.loads((work / "frame/camera.json").read_text())
    schema = json.loads((source / "api/schemas/camera.schema.json").read_text())
    jsonschema.validate(camera, schema)
    rendered = json.loads((work / "frame/truth.json").read_text())["objects"]

    r = run(kvp, "vision", "detect", "--camera", work / "frame/camera.json", "--rgb", work / "frame/rgb.png",
            "--depth", work / "frame/depth.png", "--scene", scene, "--debug-dir", work / "debug")
    if r.returncode != 0:
        print(r.stdout, r.stderr)
        return 1
    out = json.loads(r.stdout)
    found = {d["object"]: d for d in out["detections"]}
    for o in rendered:
        if not o["bottle"]:
            continue
        d = found.get(o["name"])
        if d is None:
            problems.append(f"{o['name']}: not detected")
            continue
        error = ((d["position"][0] - o["position"][0]) ** 2 + (d["position"][1] - o["position"][1]) ** 2) ** 0.5
        if error > 0.03:
            problems.append(f"{o['name']}: {error * 1000:.1f} mm from where it stands")
        if d["attributes"]["content"] != o["content"]:
            problems.append(f"{o['name']}: {d['attributes']['content']}, is {o['content']}")
    if len(out["detections"]) != sum(o["bottle"] for o in rendered):
        problems.append(f"{len(out['detections'])} detections for {sum(o['bottle'] for o in rendered)} bottles")
    for mask in ("above.png", "bottles.png", "liquid.png"):
        if not (work / "debug" / mask).is_file():
            problems.append(f"--debug-dir wrote no {mask}")
    for stage in ("back-projection", "surface", "clustering", "colour"):
        if stage not in out["stages_ms"]:
            problems.append(f"no time for stage {stage}")

    # Bad input: exit code 2 and a message naming what is wrong.
    bad_camera = work / "bad_camera.json"
    bad_camera.write_text(json.dumps(dict(camera, fx=-1)))
    (work / "junk.png").write_text("junk")
    cases = [
        (["--camera", bad_camera, "--rgb", work / "frame/rgb.png", "--depth", work / "frame/depth.png"], "fx"),
        (["--camera", work / "frame/camera.json", "--rgb", work / "none.png", "--depth", work / "frame/depth.png"],
         "no such colour image"),
        (["--camera", work / "frame/camera.json", "--rgb", work / "junk.png", "--depth", work / "frame/depth.png"],
         "not a PNG or JPEG"),
        (["--camera", work / "frame/camera.json", "--rgb", work / "frame/depth.png", "--depth", work / "frame/rgb.png"],
         "16-bit"),
    ]
    for args, needle in cases:
        r = run(kvp, "vision", "detect", *args)
        if r.returncode != 2 or needle not in r.stderr:
            problems.append(f"detect {' '.join(map(str, args))}: exit {r.returncode}, stderr {r.stderr.strip()!r}"
                            f" (expected 2 and {needle!r})")
    r = run(kvp, "vision", "render", "--scene", scene, "--out", work / "x", "--hide", "nobottle")
    if r.returncode != 2 or "nobottle" not in r.stderr:
        problems.append(f"render --hide nobottle: exit {r.returncode}, {r.stderr.strip()!r}")

    for p in problems:
        print("check_vision_cli:", p)
    print(f"check_vision_cli: {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    if len(sys.argv) != 4:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        sys.exit(2)
    sys.exit(main(*sys.argv[1:]))
