#!/usr/bin/env python3
"""Fails when a source file includes a layer above its own (docs/design.md, "Layers").

Within core/ the folders are ranked; a folder may include its own and lower-ranked ones.
api/ sits on core/, server/ on api/ and core/, and inside server/ the store is below the
service, the service below the HTTP listener, and the command line on top. Tests may include
anything. Usage: scripts/check-layers.py [ROOT]; prints every offending include and exits 1.
"""
import pathlib
import re
import sys

# Lower number = lower layer. A folder may include folders of the same or lower rank only
# when it is the same folder; across folders the rank must be strictly lower.
RANKS = {
    "core/util": 0,
    "core/geometry": 1,
    "core/hand": 2,
    "core/volume": 3,
    "core/kinematics": 3,
    "core/registration": 4,
    "core/fitting": 4,
    "core/io": 5,
    "core/phantom": 6,
    "core/mocap": 7,
    "core/export": 8,
    "api": 10,
    "server/store": 11,
    "server/service": 12,
    "server/http": 13,
    "server/cli": 14,
    "server": 15,  # main.cc
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.MULTILINE)


def layer_of(path: str):
    """The ranked folder a repository path belongs to (longest matching prefix), or None."""
    best = None
    for folder in RANKS:
        if path == folder or path.startswith(folder + "/"):
            if best is None or len(folder) > len(best):
                best = folder
    return best


def main() -> int:
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
    problems = []
    for top in ("core", "api", "server"):
        for source in sorted((root / top).rglob("*")):
            if source.suffix not in (".h", ".cc"):
                continue
            rel = source.relative_to(root).as_posix()
            own = layer_of(rel)
            for included in INCLUDE.findall(source.read_text(errors="replace")):
                if included.startswith("tests/"):
                    problems.append(f"{rel}: includes test code {included}")
                    continue
                theirs = layer_of(included)
                if theirs is None or theirs == own:
                    continue
                if RANKS[theirs] >= RANKS[own]:
                    problems.append(f"{rel} ({own}) includes {included} ({theirs}): an arrow up")
    for p in problems:
        print(p)
    if problems:
        print(f"check-layers: {len(problems)} include(s) run up the layers; see docs/design.md")
        return 1
    print("check-layers: no include runs up the layers")
    return 0


if __name__ == "__main__":
    sys.exit(main())
