"""The fusion core's include graph (issue 11.2): the improved variant's files never include
husp_fusion.h (its steps work on explicit structs, composed by husp_fusion.c), and no header
reaches itself through its includes."""

import re

from husp import REPO_ROOT

FUSION = REPO_ROOT / "firmware" / "fusion"
INCLUDE = re.compile(r'^#include "fusion/([\w.]+)"', re.M)


def includes() -> dict[str, set[str]]:
    return {p.name: set(INCLUDE.findall(p.read_text())) for p in FUSION.glob("*.[ch]")}


def test_improved_variant_does_not_include_the_dual_ekf():
    graph = includes()
    for name in ("husp_improved.c", "husp_improved.h", "husp_improved_params.h"):
        seen, todo = set(), [name]
        while todo:  # everything the file reaches, directly or not
            for inc in graph.get(todo.pop(), ()):
                if inc not in seen:
                    seen.add(inc)
                    todo.append(inc)
        assert "husp_fusion.h" not in seen, f"{name} reaches husp_fusion.h"


def test_no_include_cycle():
    graph = includes()

    def visit(node: str, path: tuple[str, ...]) -> None:
        assert node not in path, " -> ".join((*path, node))
        for inc in graph.get(node, ()):
            visit(inc, (*path, node))

    for header in (n for n in graph if n.endswith(".h")):
        visit(header, ())
