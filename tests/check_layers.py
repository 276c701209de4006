#!/usr/bin/env python3
"""The layers of libslface, checked on #include lines.

Every source and header belongs to one layer (by its path); a file may include the headers of
its own layer and of the layers below it, never above. The order (docs/ARCHITECTURE.md):

    core < face < headpose < ensemble < features < states < pipeline < io < views < research

and above them all the programs (capi, tools, examples, tests, fuzz), which may include
anything. The advanced LEM stages (include/slface/ensemble/sys/) belong to the ensemble layer;
the private headers of src/<layer>/ to their layer.

    check_layers.py [ROOT]        checks the tree at ROOT (default: this file's repository)
    check_layers.py --self-test   also proves that a violation is caught (a scratch tree with one
                                  upward #include must fail)

Exit status 0: clean; 1: violations, one line each (file:line: what, and the rule); 2: usage.
"""
import os
import re
import shutil
import sys
import tempfile

LAYERS = ["core", "face", "headpose", "ensemble", "features", "states", "pipeline", "io", "views", "research"]
RANK = {name: i for i, name in enumerate(LAYERS)}
PROGRAMS = len(LAYERS)  # capi, tools, examples, tests, fuzz: above every layer

# Source folders that are not named after their layer.
FOLDER_LAYER = {
    "exporters/elan": "io",
    "exporters/csv": "io",
    "exporters/pose": "io",
    "exporters/plot": "views",
    "exporters/video": "views",
}

INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')


def layer_of_path(rel):
    """The layer rank of a file of the repository, or None when it is not layered."""
    parts = rel.split("/")
    if rel.startswith("include/slface/") and len(parts) >= 4:
        return RANK.get(parts[2])
    if rel.startswith("src/") and len(parts) >= 3:
        return RANK.get(parts[1])
    for folder, layer in FOLDER_LAYER.items():
        if rel.startswith(folder + "/"):
            return RANK[layer]
    if parts[0] in ("capi", "tools", "examples", "tests", "fuzz"):
        return PROGRAMS
    return None


def layer_of_include(target):
    """The layer rank of an included header, or None for a header outside the layers."""
    parts = target.split("/")
    if target.startswith("slface/") and len(parts) >= 3:
        return RANK.get(parts[1])
    # private headers of src/<layer>/ ("core/image.hpp") and of the exporters ("elan/...")
    if len(parts) >= 2:
        if parts[0] in RANK:
            return RANK[parts[0]]
        for folder, layer in FOLDER_LAYER.items():
            if folder.split("/")[1] == parts[0]:
                return RANK[layer]
    return None


def check(root):
    problems = []
    flat = re.compile(r"^slface/[a-z_]+\.hpp$")
    for top in ("include", "src", "exporters", "capi", "tools", "examples", "fuzz"):
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            for name in sorted(files):
                if not name.endswith((".hpp", ".cpp", ".h", ".c")):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                own = layer_of_path(rel)
                if rel.startswith("include/slface/") and own is None and rel != "include/slface/slface.hpp":
                    problems.append(f"{rel}: a public header outside the layer folders ({', '.join(LAYERS)})")
                    continue
                with open(path, encoding="utf-8", errors="replace") as f:
                    for number, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if not m:
                            continue
                        target = m.group(1)
                        if flat.match(target) and target != "slface/slface.hpp":
                            problems.append(f"{rel}:{number}: includes <{target}>, a header outside the layer folders")
                            continue
                        if own is None or own == PROGRAMS:
                            continue
                        theirs = layer_of_include(target)
                        if target == "slface/slface.hpp":
                            theirs = PROGRAMS
                        if theirs is not None and theirs > own:
                            problems.append(
                                f"{rel}:{number}: the {LAYERS[own]} layer includes <{target}> of the higher "
                                f"{LAYERS[theirs] if theirs < PROGRAMS else 'umbrella'} layer "
                                f"(order: {' < '.join(LAYERS)})")
    return problems


def self_test(root):
    """A copy of the tree with one upward include must fail, naming the file and line."""
    scratch = tempfile.mkdtemp(prefix="slface-layers-")
    try:
        for top in ("include", "src", "exporters"):
            shutil.copytree(os.path.join(root, top), os.path.join(scratch, top))
        victim = os.path.join(scratch, "src", "features", "facial_features.cpp")
        with open(victim, "a", encoding="utf-8") as f:
            f.write('\n#include "slface/io/eaf.hpp"\n')
        problems = check(scratch)
        expected = [p for p in problems if p.startswith("src/features/facial_features.cpp:") and "io/eaf.hpp" in p]
        if not expected or len(problems) != len(expected):
            print("self-test FAILED: the injected upward include was not reported alone:", problems)
            return False
        print("self-test: the injected violation is reported:", expected[0])
        return True
    finally:
        shutil.rmtree(scratch)


def main(argv):
    args = [a for a in argv if a != "--self-test"]
    if len(args) > 1 or any(a.startswith("-") for a in args):
        print(__doc__)
        return 2
    root = args[0] if args else os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    problems = check(root)
    for p in problems:
        print(p)
    ok = not problems
    if "--self-test" in argv:
        ok = self_test(root) and ok
    if ok:
        print(f"layers: clean ({' < '.join(LAYERS)} < programs)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
