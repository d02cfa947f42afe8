"""Leaf nodes of mission trees and the node library (no MuJoCo, no simulator).

Importing the package registers BehaviorTree.CPP's built-in nodes in ``registry.REGISTRY``.
"""

# imported for their registration of the node types
from icedock.behaviors import (  # noqa: F401
    controls,
    decorators,
    docking,
    guidance,
    leaves,
    scores,
)
