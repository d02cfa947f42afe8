"""The canonical YAML form of a mission (``icedock fmt``), used to compare missions.

One spelling per meaning, so two files that mean the same mission format to the same text:
a node without parameters is its bare type; parameters come as a flow mapping in the order the
node declares its ports (``name`` first, SubTree remappings after, sorted, then the pre/post
conditions in BT.CPP's order); a control's children
are a list (``Type: [...]``, or ``children:`` after its parameters); a decorator's child is
``child:``; blackboard references are quoted strings, and so are output ports' entries (``x`` is
written ``"{x}"``).  Comments are not kept: the canonical form
is for comparing and round-tripping (YAML and XML), not for rewriting files in place.
"""

from __future__ import annotations

import io
from typing import Any

from icedock.behaviors.node import CONDITIONS, NodeKind
from icedock.behaviors.registry import REGISTRY, Registry
from icedock.missions.model import Mission, NodeSpec
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq


def _flow(values: list[Any] | dict[str, Any]) -> CommentedSeq | CommentedMap:
    out = CommentedSeq(values) if isinstance(values, list) else CommentedMap(values)
    out.fa.set_flow_style()
    return out


def _ordered_params(spec: NodeSpec, registry: Registry) -> dict[str, Any]:
    ports = registry[spec.type].ports
    keys = [k for k in ports if k in spec.params] + sorted(k for k in spec.params if k not in ports)
    params: dict[str, Any] = {"name": spec.name} if spec.name else {}
    for k in keys:
        v = spec.params[k].value
        if k in ports:
            v = ports[k].spelled(v)  # x and "{x}" name the same entry: one spelling
        params[k] = _flow(list(v)) if isinstance(v, list) else v
    params.update((k, spec.conditions[k].value) for k in CONDITIONS if k in spec.conditions)
    return params


def node_data(spec: NodeSpec, registry: Registry = REGISTRY) -> Any:
    """The canonical YAML data of one (validated) node."""
    params = _ordered_params(spec, registry)
    kind = registry[spec.type].kind
    children = [node_data(c, registry) for c in spec.children]
    if kind is NodeKind.DECORATOR:
        body = CommentedMap(params)
        body["child"] = children[0]
        return CommentedMap({spec.type: body})
    if children:
        if not params:
            return CommentedMap({spec.type: CommentedSeq(children)})
        body = CommentedMap(params)
        body["children"] = CommentedSeq(children)
        return CommentedMap({spec.type: body})
    if not params:
        return spec.type
    return CommentedMap({spec.type: _flow(params)})


def dump(mission: Mission, registry: Registry = REGISTRY) -> str:
    """The canonical text of the mission's own file (its includes stay references)."""
    data = CommentedMap()
    if mission.scenario is not None:
        data["scenario"] = mission.scenario
    if mission.main is not None:
        data["main"] = mission.main
    if mission.includes:
        data["include"] = CommentedSeq(i.path for i in mission.includes)
    data["trees"] = CommentedMap(
        (t.id, node_data(t.valid_root, registry)) for t in mission.own_trees()
    )
    yaml = YAML(typ="rt")
    yaml.width = 100
    yaml.indent(mapping=2, sequence=4, offset=2)
    out = io.StringIO()
    yaml.dump(data, out)
    return out.getvalue()
