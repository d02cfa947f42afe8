"""A validated mission drawn as text or Graphviz DOT (``icedock tree``), subtrees expanded.

Drawn from the mission model rather than with ``py_trees.display.dot_tree``: py_trees only
knows its own composite classes for shapes and shows names, while a mission reader wants each
node's kind and parameters.
"""

from __future__ import annotations

import json
from collections.abc import Iterator

from icedock.behaviors.node import NodeKind
from icedock.behaviors.registry import REGISTRY, Registry
from icedock.missions.model import Mission, NodeSpec

_SHAPES = {
    NodeKind.CONTROL: "box",
    NodeKind.DECORATOR: "octagon",
    NodeKind.SUBTREE: "box3d",
    NodeKind.ACTION: "ellipse",
    NodeKind.CONDITION: "diamond",
}


def _label(spec: NodeSpec) -> str:
    params = " ".join(f"{k}={p.value}" for k, p in [*spec.params.items(), *spec.conditions.items()])
    name = f' "{spec.name}"' if spec.name else ""
    return f"{spec.type}{name}" + (f"  {params}" if params else "")


def _children(mission: Mission, spec: NodeSpec) -> list[NodeSpec]:
    if spec.type == "SubTree":
        return [mission.trees[spec.params["id"].value].valid_root]
    return spec.children


def text_tree(mission: Mission) -> str:
    """The main tree as an indented outline (``icedock tree``), one node a line."""
    main = mission.main_tree
    lines = [main.id]

    def draw(spec: NodeSpec, prefix: str, last: bool) -> None:
        lines.append(f"{prefix}{'└── ' if last else '├── '}{_label(spec)}")
        children = _children(mission, spec)
        for i, child in enumerate(children):
            draw(child, prefix + ("    " if last else "│   "), i == len(children) - 1)

    draw(main.valid_root, "", True)
    return "\n".join(lines) + "\n"


def dot_tree(mission: Mission, registry: Registry = REGISTRY) -> str:
    """The main tree as a Graphviz digraph (``icedock tree --dot``), shapes by node kind."""
    lines = [
        f"digraph {json.dumps(mission.main)} {{",
        "  ordering=out;",
        '  node [fontname="Helvetica"];',
    ]
    counter = iter(range(1 << 30))

    def draw(spec: NodeSpec) -> Iterator[str]:
        me = f"n{next(counter)}"
        shape = _SHAPES[registry[spec.type].kind]
        yield f"  {me} [label={json.dumps(_label(spec))}, shape={shape}];"
        for child in _children(mission, spec):
            child_lines = list(draw(child))
            yield child_lines[0]
            yield f"  {me} -> {child_lines[0].split()[0]};"
            yield from child_lines[1:]

    lines.extend(draw(mission.main_tree.valid_root))
    lines.append("}")
    return "\n".join(lines) + "\n"
