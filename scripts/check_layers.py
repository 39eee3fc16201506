#!/usr/bin/env python3
"""The include graph of core/, checked: every #include "core/..." points at the file's own
folder or a folder below it in LAYERS, no two files include each other, and nothing under core/ includes server/, fit/, cli/ or
clients/. Prints the graph between folders (--graph), or each edge that runs back up; exits 1
when there is one. Run by ctest as layers.core."""
import argparse
import pathlib
import re
import sys

# Bottom first. A folder may include its own files and any folder before it.
LAYERS = ["base", "math", "model", "surface", "avatar", "formats", "export", "request", "rig"]
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--root", default=str(pathlib.Path(__file__).resolve().parent.parent))
    parser.add_argument("--graph", action="store_true", help="print the folder-to-folder edges")
    args = parser.parse_args()
    core = pathlib.Path(args.root) / "core"
    rank = {name: i for i, name in enumerate(LAYERS)}
    bad, edges, files = [], {}, {}
    folders = {p.name for p in core.iterdir() if p.is_dir()}
    for unknown in sorted(folders - set(LAYERS)):
        bad.append(f"core/{unknown}/: a folder that is not in LAYERS")
    for f in sorted(core.rglob("*")):
        if f.suffix not in (".h", ".cpp") or not f.is_file():
            continue
        rel = f.relative_to(core)
        if len(rel.parts) != 2:
            bad.append(f"core/{rel}: a source outside the layer folders")
            continue
        own = rel.parts[0]
        for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            m = INCLUDE.match(line)
            if not m:
                continue
            target = m.group(1).split("/")
            if target[0] != "core":
                if target[0] in ("server", "fit", "cli", "clients", "tests", "bench", "fuzz"):
                    bad.append(f"core/{rel}:{n}: includes {m.group(1)}, outside the library")
                continue
            if len(target) != 3 or target[1] not in rank:
                bad.append(f"core/{rel}:{n}: includes {m.group(1)}, not core/LAYER/FILE")
                continue
            to = target[1]
            files.setdefault(f"{own}/{f.stem}", set()).add(f"{to}/{pathlib.Path(target[2]).stem}")
            edges.setdefault((own, to), 0)
            edges[(own, to)] += 1
            if own in rank and rank[to] > rank[own]:
                bad.append(f"core/{rel}:{n}: {own} includes {m.group(1)}, a layer above it")
    # No cycle between files either (a folder's files may include each other, one way only).
    state = {}

    def visit(node, path):
        state[node] = 1
        for nxt in sorted(files.get(node, ())):
            if nxt == node:
                continue
            if state.get(nxt) == 1:
                bad.append("include cycle: " + " -> ".join(path[path.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = 2

    for node in sorted(files):
        if node not in state:
            visit(node, [node])
    if args.graph:
        for (a, b), count in sorted(edges.items(), key=lambda e: (rank.get(e[0][0], 99), rank[e[0][1]])):
            if a != b:
                print(f"{a} -> {b} ({count})")
    for line in bad:
        print(line)
    if bad:
        return 1
    print(f"layers: {len(LAYERS)} folders, {sum(edges.values())} includes, none runs back up")
    return 0


if __name__ == "__main__":
    sys.exit(main())
