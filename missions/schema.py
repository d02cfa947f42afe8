"""JSON Schema of mission files, generated from the node registry (``icedock schema``).

Point an editor's YAML plug-in at it (``# yaml-language-server: $schema=mission.schema.json``)
to get completion of node types and parameters and checks of types and ranges while typing.
The schema cannot follow subtrees or blackboard references: ``icedock validate`` still has the
last word.
"""

from __future__ import annotations

from typing import Any

from icedock.behaviors.node import CONDITIONS, NodeKind
from icedock.behaviors.registry import REGISTRY, NodeModel, Registry

SCHEMA_URI = "https://json-schema.org/draft/2020-12/schema"
_NODE = {"$ref": "#/$defs/node"}


def _node_schema(model: NodeModel) -> dict[str, Any]:
    props: dict[str, Any] = {
        "name": {"type": "string", "description": "the node's name in logs and displays"}
    }
    props.update({name: port.schema() for name, port in model.ports.items()})
    props.update(
        {
            name: {"type": "string", "description": "pre/post-condition script (BT.CPP)"}
            for name in CONDITIONS
        }
    )
    body: dict[str, Any] = {
        "type": "object",
        "properties": props,
        "additionalProperties": {"type": ["string", "number", "boolean"]}
        if model.open_ports
        else False,
    }
    required = [p.name for p in model.ports.values() if p.required]
    if model.kind is NodeKind.DECORATOR:
        props["child"] = _NODE
        required.append("child")
    elif model.kind is NodeKind.CONTROL:
        props["children"] = {"type": "array", "items": _NODE}
    if required:
        body["required"] = required
    alternatives = [body]
    if model.kind is NodeKind.CONTROL:
        alternatives.append({"type": "array", "items": _NODE})
    if not required and model.children[0] == 0:
        alternatives.append({"type": "null"})
    return {
        "type": "object",
        "description": model.description,
        "properties": {model.id: {"anyOf": alternatives}},
        "required": [model.id],
        "additionalProperties": False,
    }


def mission_schema(registry: Registry = REGISTRY) -> dict[str, Any]:
    """The schema of mission files that use ``registry``'s nodes (``icedock schema``)."""
    models = registry.models()
    defs = {f"node-{m.id}": _node_schema(m) for m in models}
    bare = [
        m.id for m in models if m.children[0] == 0 and not any(p.required for p in m.ports.values())
    ]
    defs["node"] = {"anyOf": [{"enum": bare}] + [{"$ref": f"#/$defs/node-{m.id}"} for m in models]}
    return {
        "$schema": SCHEMA_URI,
        "title": "icedock mission",
        "type": "object",
        "properties": {
            "main": {"type": "string", "description": "ID of the tree to run"},
            "scenario": {
                "type": "string",
                "description": (
                    "the scenario `icedock run` uses without --scenario, e.g. basin:docked"
                ),
            },
            "include": {
                "anyOf": [{"type": "string"}, {"type": "array", "items": {"type": "string"}}],
                "description": "mission files whose trees this one uses, relative to it",
            },
            "trees": {"type": "object", "minProperties": 1, "additionalProperties": _NODE},
        },
        "required": ["trees"],
        "additionalProperties": False,
        "$defs": defs,
    }
