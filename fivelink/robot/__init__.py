"""The robots: URDF -> Pinocchio -> symbolic CasADi dynamics, and the walker's coordinates."""

from .model import CartPole, Walker, load_urdf, shipped_urdf
from .symbolic import SymbolicModel

__all__ = ["Walker", "CartPole", "SymbolicModel", "load_urdf", "shipped_urdf"]
