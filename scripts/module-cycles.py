#!/usr/bin/env python3
"""Checks that no two modules of a crate import each other, directly or
through others (ARCHITECTURE.md: inside a crate, as between crates, arrows
run one way).

A module is a file under `crates/*/src` (a `mod.rs` stands for its
folder). A path `crate::...`, `super::...` or `self::...` in module A
outside its `#[cfg(test)]` part that names module B is an arrow between
the children of their deepest common parent that hold A and B: so
`dataset/generator.rs` naming `crate::realization` is an arrow `dataset ->
realization`, and naming `super::traffic` is `dataset::generator ->
dataset::traffic`. Tests may import freely. Exits 1 and prints each cycle.
"""

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def module_path(src: Path, file: Path) -> tuple:
    rel = file.relative_to(src).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "mod":
        parts.pop()
    return tuple(parts)


def non_test_text(text: str) -> str:
    cut = text.find("#[cfg(test)]")
    return text if cut < 0 else text[:cut]


PATH = r"[a-z_][a-z0-9_]*(?:::[a-z_][a-z0-9_]*)*"


def references(path: tuple, text: str) -> set:
    """Module paths (tuples from the crate root) that `text` names."""
    text = re.sub(r"//[^\n]*", "", text)
    refs = set()
    for prefix, base in (("crate", ()), ("super", path[:-1]), ("self", path)):
        for m in re.finditer(rf"\b{prefix}::(?:({PATH})|\{{([^}}]*)\}})", text):
            if m.group(1):
                refs.add(base + tuple(m.group(1).split("::")))
            else:
                for item in re.findall(rf"(?:^|,)\s*({PATH})", m.group(2)):
                    refs.add(base + tuple(item.split("::")))
    return refs


def graphs(src: Path) -> dict:
    """For each parent module, the arrows between its child modules."""
    files = {module_path(src, f): f for f in src.rglob("*.rs")}
    modules = set(files) - {("lib",), ("main",)}
    out = {}
    for path, f in files.items():
        if path in (("lib",), ("main",)):
            continue
        for ref in references(path, non_test_text(f.read_text())):
            # The deepest common parent: the arrow runs between its children.
            k = 0
            while k < min(len(path), len(ref)) and path[k] == ref[k]:
                k += 1
            if k >= len(path) or k >= len(ref):
                continue  # into itself, or a parent into its child
            a, b = path[: k + 1], ref[: k + 1]
            if b in modules:
                out.setdefault(path[:k], {}).setdefault(a, set()).add(b)
    return out


def cycles(edges: dict) -> list:
    found, state, stack = [], {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in sorted(edges.get(m, ())):
            if state.get(n) == "open":
                found.append(stack[stack.index(n):] + [n])
            elif n not in state:
                visit(n)
        stack.pop()
        state[m] = "done"

    for m in sorted(edges):
        if m not in state:
            visit(m)
    return found


def main() -> int:
    bad = 0
    for src in sorted(ROOT.glob("crates/*/src")) + [ROOT / "py-bindings/src"]:
        if not src.is_dir():
            continue
        for parent, edges in sorted(graphs(src).items()):
            for c in cycles(edges):
                names = " -> ".join("::".join(m) for m in c)
                print(f"{src.parent.name}: {names}")
                bad += 1
    if bad:
        print(f"{bad} module cycle(s); move the shared piece to the module that owns it")
        return 1
    print("no module cycles")
    return 0


if __name__ == "__main__":
    sys.exit(main())
