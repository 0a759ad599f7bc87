"""Model-agnostic nonlinear MPC: multiple-shooting NLP, receding-horizon controllers,
closed-loop simulation and metrics. Takes a CasADi f(x, u), sizes, weights and bounds,
and for a state on a Lie group (a quaternion in x) its difference and integrate."""

from .closed_loop import Plant, SimulationResult, simulate
from .controller import DEFAULT_BACKEND, RegulatorNMPC, SolveResult, TrackingNMPC
from .errors import ConfigurationError, NMPCError
from .metrics import TrackingMetrics, tracking_metrics
from .ocp import OCP
from .solvers import BACKENDS
from .state_space import StateSpace

__all__ = [
    "OCP",
    "StateSpace",
    "TrackingNMPC",
    "RegulatorNMPC",
    "SolveResult",
    "simulate",
    "Plant",
    "SimulationResult",
    "TrackingMetrics",
    "tracking_metrics",
    "BACKENDS",
    "DEFAULT_BACKEND",
    "NMPCError",
    "ConfigurationError",
]
