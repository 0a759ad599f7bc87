"""A 3D robot under NMPC: solo12 standing on four point contacts, recovering from a
push (the rigid-body model for the controller, the full model as the plant)."""

from .balance import BalanceConfig, BalanceRun, balance
from .solo12 import Solo12

__all__ = ["Solo12", "BalanceConfig", "BalanceRun", "balance"]
