"""Leaf nodes of mission trees and the node library (no MuJoCo, no simulator).

Importing the package registers BehaviorTree.CPP's built-in nodes in ``registry.REGISTRY``.
"""

from icedock.behaviors import controls, decorators, docking, guidance, leaves, scores  # noqa: F401  (registration)
