"""The world: scenes (procedural apartments and real floor plans), a batched
differential-drive robot, a 2D semantic depth camera and geodesic distances.

Everything here is headless and batched: one :class:`~mosab.sim.world.World`
steps N robots in N scenes as arrays.
"""
from mosab.sim.scene import Scene, SemanticClass, SceneError

__all__ = ["Scene", "SemanticClass", "SceneError"]
