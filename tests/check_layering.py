#!/usr/bin/env python3
"""The house's rules, checked from its own files (ctest Layering.*).

1. Includes follow the links: a file of module X may include the headers of
   X and of the agnav modules X's target links directly (its
   target_link_libraries in X/CMakeLists.txt), nothing else. So a new
   dependency is a line in CMakeLists.txt, where a reader sees it.
2. The module graph has no cycle.
3. Includes are sorted within each block (clang-format's SortIncludes with
   IncludeBlocks: Preserve and Google's include categories).
4. No include runs upward: MODULES lists the modules bottom to top, and a
   file includes only modules listed before its own.

It also prints the house's measure (issue 34): each module's lines (its .h
and .cc files) and layer (1 + the highest layer it links), the largest
module's share of all the lines (the goal: under 15%), and the
module-to-module includes with the count of those running upward.

Usage: check_layering.py SOURCE_DIR  (exit 1 and one line per breach)
"""
import os
import re
import sys

# Bottom to top: a module may link only modules listed before it.
MODULES = ["base", "store", "nav", "render", "ingest", "sim", "report", "vlm", "agent", "jobs",
           "review", "bench", "cli", "python"]
TARGETS = {"agnav": "cli", "agnav_python": "python"}
INCLUDE = re.compile(r'^\s*#\s*include\s+([<"])([^>"]+)[>"]')


def link_calls(text):
    """(target, [agnav modules]) of every target_link_libraries call."""
    for m in re.finditer(r"target_link_libraries\s*\(", text):
        depth, i = 1, m.end()
        while depth and i < len(text):
            depth += {"(": 1, ")": -1}.get(text[i], 0)
            i += 1
        body = re.sub(r"#[^\n]*", "", text[m.end():i - 1]).split()
        if body:
            yield body[0], re.findall(r"agnav::(\w+)", " ".join(body[1:]))


def module_links(root):
    links = {}
    for mod in MODULES:
        path = os.path.join(root, mod, "CMakeLists.txt")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            text = f.read()
        for target, deps in link_calls(text):
            name = TARGETS.get(target, target[len("agnav_"):] if target.startswith("agnav_") else None)
            if name == mod:
                links.setdefault(mod, set()).update(deps)
        links.setdefault(mod, set())
    return links


def category(line_kind, path):
    # Google style's IncludeCategories.
    if line_kind == "<":
        if re.match(r"ext/.*\.h$", path):
            return 2
        return 1 if path.endswith(".h") else 2
    return 3


def sort_breaches(rel, lines):
    out = []
    block = []
    stem = os.path.splitext(rel)[0]

    def check(block):
        keys = []
        for n, kind, path in block:
            main = rel.endswith(".cc") and kind == '"' and os.path.splitext(path)[0] == stem
            keys.append((0 if main else category(kind, path), path))
        if keys != sorted(keys):
            out.append(f"{rel}:{block[0][0]}: includes not sorted: " +
                       ", ".join(p for _, _, p in block))

    for n, line in enumerate(lines, 1):
        m = INCLUDE.match(line)
        if m:
            block.append((n, m.group(1), m.group(2)))
        else:
            if block:
                check(block)
            block = []
    if block:
        check(block)
    return out


def layers(links):
    """The layer of each module: 1 for one that links none, else 1 + its deps' highest."""
    out = {}

    def layer(mod, seen):
        if mod not in out:
            deps = [d for d in links.get(mod, ()) if d in links and d not in seen]
            out[mod] = 1 + max((layer(d, seen | {mod}) for d in deps), default=0)
        return out[mod]

    for mod in links:
        layer(mod, frozenset())
    return out


def print_measure(links, lines_of, crossing, pairs, upward):
    """Each module's lines and layer, the largest one's share, the includes between modules."""
    total = sum(lines_of.values())
    layer = layers(links)
    order = [m for m in MODULES if m in links]
    print(f"{'module':<8} {'lines':>6} {'share':>6} {'layer':>5}")
    for mod in order:
        share = 100.0 * lines_of[mod] / total if total else 0
        print(f"{mod:<8} {lines_of[mod]:>6} {share:>5.1f}% {layer[mod]:>5}")
    if total:
        largest = max(order, key=lambda m: lines_of[m])
        print(f"check_layering: {total} lines in {len(order)} modules on "
              f"{max(layer.values())} layers; the largest, {largest}/, holds "
              f"{100.0 * lines_of[largest] / total:.1f}% of them (goal: under 15%)")
    print(f"check_layering: {pairs} module-to-module includes ({crossing} #include lines), "
          f"{upward} running upward")


def main(root):
    links = module_links(root)
    breaches = []
    for mod, deps in links.items():
        for dep in deps:
            if dep not in links:
                breaches.append(f"{mod}/CMakeLists.txt: links agnav::{dep}, which is no module")
    # Cycles: depth-first search over the link graph.
    state = {}

    def visit(mod, trail):
        state[mod] = "open"
        for dep in sorted(links.get(mod, ())):
            if state.get(dep) == "open":
                breaches.append("module cycle: " + " -> ".join(trail + [mod, dep]))
            elif dep in links and dep not in state:
                visit(dep, trail + [mod])
        state[mod] = "done"

    for mod in links:
        if mod not in state:
            visit(mod, [])
    files = 0
    lines_of = {mod: 0 for mod in links}
    crossing = upward = 0  # includes of another module, and of them those running upward
    pairs = set()  # (module, module it includes)
    for mod in links:
        for dirpath, _, names in os.walk(os.path.join(root, mod)):
            for name in sorted(names):
                if not name.endswith((".h", ".cc")):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, root)
                with open(path, encoding="utf-8") as f:
                    lines = f.read().split("\n")
                files += 1
                lines_of[mod] += len(lines) - (lines[-1] == "")
                for n, line in enumerate(lines, 1):
                    m = INCLUDE.match(line)
                    if not m or m.group(1) != '"':
                        continue
                    top = m.group(2).split("/")[0]
                    if top not in links or top == mod:
                        continue
                    crossing += 1
                    pairs.add((mod, top))
                    if top not in links[mod]:
                        breaches.append(f"{rel}:{n}: includes {m.group(2)}, but {mod}/ does not "
                                        f"link agnav::{top}")
                    if MODULES.index(top) > MODULES.index(mod):
                        upward += 1
                        breaches.append(f"{rel}:{n}: includes {m.group(2)}, which runs upward "
                                        f"({top}/ is listed above {mod}/ in MODULES)")
                breaches.extend(sort_breaches(rel, lines))
    # tests/: sorted includes too (they may include any module: they link what they test).
    for dirpath, _, names in os.walk(os.path.join(root, "tests")):
        for name in sorted(names):
            if name.endswith((".h", ".cc")):
                path = os.path.join(dirpath, name)
                with open(path, encoding="utf-8") as f:
                    breaches.extend(sort_breaches(os.path.relpath(path, root), f.read().split("\n")))
                files += 1
    for b in breaches:
        print(b)
    print_measure(links, lines_of, crossing, len(pairs), upward)
    print(f"check_layering: {len(links)} modules, {files} files, {len(breaches)} breaches")
    return 1 if breaches or files == 0 else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "."))
