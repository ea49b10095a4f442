#!/usr/bin/env python3
"""Lists circles between the modules of each workspace crate.

A module m depends on a module n when a `use` or a path in m's files names
`crate::n…`, `super::n…` or `self::n…` (resolved to a module path of the same
crate; a name re-exported by a parent, such as `crate::KMeans` from lib.rs,
counts as the module it comes from). Test modules (`#[cfg(test)] mod tests` at the end of a file) are left
out: a test may use whatever it tests. Nested modules count as their parent
file's module, and an edge from a module to one of its own descendants or
ancestors is not a circle (a parent re-exporting its children is normal).

Usage: scripts/module_cycles.py [crates/...]   (default: every crate under crates/)
Exit status 1 if any circle is found.
"""
import os
import re
import sys

PATH = re.compile(r"\b(crate|super|self)((?:::[A-Za-z_][A-Za-z0-9_]*)+)")
USE_GROUP = re.compile(r"\buse\s+(crate|super|self)::\{([^;]*)\};", re.S)


def modules(src):
    """module path (tuple) -> file, for every .rs file below src."""
    out = {}
    for root, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            rel = os.path.relpath(os.path.join(root, f), src)[:-3].split(os.sep)
            if rel[-1] in ("mod", "lib", "main"):
                rel = rel[:-1]
            out[tuple(rel)] = os.path.join(root, f)
    return out


def strip_tests(text):
    m = re.search(r"#\[cfg\(test\)\]\s*mod\s+tests\s*\{", text)
    text = text[: m.start()] if m else text
    # Drop comments (doc links name paths without depending on them).
    return re.sub(r"//[^\n]*", "", text)


REEXPORT = re.compile(r"\bpub(?:\([a-z]+\))?\s+use\s+((?:[A-Za-z_][A-Za-z0-9_]*::)*)(\{[^;]*\}|[A-Za-z_][A-Za-z0-9_]*)\s*;")


def reexports(mods):
    """(module, name) -> the module path a `pub use` in that module points at."""
    out = {}
    for here, f in mods.items():
        with open(f, encoding="utf-8") as fh:
            text = strip_tests(fh.read())
        for prefix, names in REEXPORT.findall(text):
            parts = [p for p in prefix.split("::") if p]
            if parts and parts[0] in ("crate", "self", "super"):
                kind, parts = parts[0], parts[1:]
            else:
                kind = "self"
            for name in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", names):
                if name != "self":
                    out[(here, name)] = (kind, parts)
    return out


def resolve(mods, here, kind, parts, table=None):
    """The longest existing module path that `kind::parts` names from `here`;
    a name re-exported by the module reached is followed to its source."""
    if kind == "crate":
        base = ()
    elif kind == "self":
        base = here
    else:
        base = here[:-1]
    path = base + tuple(parts)
    full = path
    while path and path not in mods:
        path = path[:-1]
    if table is not None and len(full) > len(path):
        target = table.get((path, full[len(path)]))
        if target is not None:
            kind2, parts2 = target
            to = resolve(mods, path, kind2, parts2)
            if to != path:
                return to
    return path


def edges(mods):
    table = reexports(mods)
    out = {m: set() for m in mods}
    for here, f in mods.items():
        with open(f, encoding="utf-8") as fh:
            text = strip_tests(fh.read())
        refs = [(k, p.split("::")[1:]) for k, p in PATH.findall(text)]
        for kind, body in USE_GROUP.findall(text):
            for item in re.split(r",", body):
                item = item.strip().split("::")
                if item and item[0] and item[0] not in ("self",):
                    refs.append((kind, [s.strip("{} ") for s in item]))
        for kind, parts in refs:
            to = resolve(mods, here, kind, parts, table)
            if to == here or to[: len(here)] == here or here[: len(to)] == to:
                continue
            out[here].add(to)
    return out


def cycles(graph):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, comps = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(comp)

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            visit(v)
    return comps


def main():
    crates = sys.argv[1:] or sorted(
        os.path.join("crates", c) for c in os.listdir("crates")
    )
    found = False
    for c in crates:
        src = os.path.join(c, "src")
        if not os.path.isdir(src):
            continue
        g = edges(modules(src))
        for comp in cycles(g):
            found = True
            names = sorted("::".join(m) or "crate" for m in comp)
            print(f"{c}: circle through {', '.join(names)}")
            for m in sorted(comp):
                for w in sorted(g[m] & set(comp)):
                    print(f"    {'::'.join(m) or 'crate'} -> {'::'.join(w) or 'crate'}")
    if not found:
        print("no module circles")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
