"""pneumaroll: heavy-truck drive-axle air suspension (OE and balanced plumbing) coupled with a
9-DOF truck model, after "Pneumatically Balanced Heavy Truck Air Suspensions for Improved Roll
Stability" (SAE 2015).

This package is the physics only (no FMI code).  The FMUs (``fmus/``) and the co-simulation
master (``orchestrator/``) call it, so every equation exists once.
"""
from .airspring import Airspring
from .constants import G, P_ATM, R_AIR, SPEED_OF_SOUND, T_REF
from .errors import PhysicsError
from .hose import HoseGeometry, hose_flow, pressure_drop
from .layout import BALANCED, CLOSED, CORNERS, LAYOUTS, OE, Hose, Layout, LayoutError, Node, Valve, get_layout
from .network import PneumaticNetwork
from .orifice import flow_function, orifice_flow
from .parameters import ParameterError, PneumaticParams, TruckParams
from .results import SimulationResult
from .semitrailer_parameters import SemitrailerParams
from .semitrailer_stepper import SemitrailerStepper
from .stepper import PneumaticStepper
from .stepping import Stepper
from .truck import ALL_CORNERS, TruckModel
from .truck_stepper import TruckStepper
from .valve import LevelingValveModel
from .yaw_parameters import YawPlaneParams
from .yaw_stepper import YawPlaneStepper

__version__ = "0.2.0"


def __getattr__(name):
    # The reference needs scipy; import it only when asked so that the FMUs, which carry this
    # package, need nothing but numpy.
    if name in ("CoupledSystem", "simulate_reference"):
        from . import reference
        return getattr(reference, name)
    raise AttributeError(f"module 'pneumaroll' has no attribute {name!r}")

__all__ = [
    "Airspring", "G", "P_ATM", "R_AIR", "SPEED_OF_SOUND", "T_REF", "HoseGeometry", "hose_flow",
    "pressure_drop", "BALANCED", "CLOSED", "CORNERS", "LAYOUTS", "OE", "Hose", "Layout",
    "LayoutError", "Node", "Valve", "get_layout", "PneumaticNetwork", "flow_function",
    "orifice_flow", "ParameterError", "PneumaticParams", "TruckParams", "CoupledSystem",
    "simulate_reference", "SimulationResult", "PhysicsError", "PneumaticStepper", "ALL_CORNERS",
    "TruckModel", "LevelingValveModel", "Stepper", "TruckStepper", "YawPlaneParams",
    "YawPlaneStepper", "SemitrailerParams", "SemitrailerStepper", "__version__",
]
