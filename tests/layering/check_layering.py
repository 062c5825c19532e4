#!/usr/bin/env python3
"""Fails when an engine module includes a header of a module it may not use.

The allowed arrows are those of docs/design.md ("who may include whom"); a
module may also use what those modules use (the closure), since their public
headers expose it. Only quoted includes whose first path component names a
module are checked: `#include "geometry/convex.h"` is module `geometry`.

usage: check_layering.py ENGINE_DIR      exit 0 = clean, 1 = violations, 2 = usage
"""
import pathlib
import re
import sys

ARROWS = {
    "core": [],
    "knowledge": ["core"],
    "geometry": ["core"],
    "collision": ["geometry"],
    "kinematics": ["geometry"],
    "motion": ["kinematics", "collision"],
    "kvp": ["knowledge", "motion"],
    "execution": ["kvp"],
    "vision": ["geometry"],
    "cli": ["kvp", "execution", "vision"],
}

INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"')
SOURCE_SUFFIXES = {".h", ".hpp", ".cpp", ".cc", ".cxx", ".inl"}


def allowed(module):
    seen, stack = {module}, [module]
    while stack:
        for dep in ARROWS[stack.pop()]:
            if dep not in seen:
                seen.add(dep)
                stack.append(dep)
    return seen


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    engine = pathlib.Path(argv[1])
    if not engine.is_dir():
        print(f"check_layering: {engine}: not a directory", file=sys.stderr)
        return 2
    violations = 0
    for module in sorted(ARROWS):
        may_use = allowed(module)
        root = engine / module
        if not root.is_dir():
            continue
        for path in sorted(root.rglob("*")):
            if path.suffix not in SOURCE_SUFFIXES or not path.is_file():
                continue
            for lineno, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                m = INCLUDE.match(line)
                if not m:
                    continue
                target = m.group(1).split("/")[0]
                if target in ARROWS and target not in may_use:
                    print(f"{path}:{lineno}: module '{module}' includes \"{m.group(1)}\" "
                          f"of module '{target}'; it may use only: {', '.join(sorted(may_use))}")
                    violations += 1
    if violations:
        print(f"check_layering: {violations} violation(s)")
        return 1
    print("check_layering: clean")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
