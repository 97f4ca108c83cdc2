"""C-space contact geometry: world files, contacts, manifolds and their graph.

This subpackage imports no other featuregraph subpackage.
"""

from .errors import FeatureGraphError, InputError, WorldError, FormatError, GeometryError
from .world import World, load_world

__all__ = ["FeatureGraphError", "InputError", "WorldError", "FormatError", "GeometryError",
           "World", "load_world"]
