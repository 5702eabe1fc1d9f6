"""fem — a small 3-D Timoshenko space-frame finite-element library.

numpy/scipy only.  Two-node 12-DOF beam elements (Timoshenko "exact"
element, Euler–Bernoulli, and the paper's linear reduced-integration
element), paper ``t = t2·t1`` or reference-vector orientation, concentrated
masses, supports, hinges with torsional springs, sparse assembly with
mechanism checks, modal analysis, Rayleigh damping, Newmark-β and exact
modal transient analysis, residual-vibration metrics and a JSON-able model
exchange format.

Units are SI throughout: m, kg, s, N, Pa, rad.

Modules: :mod:`fem.errors`, :mod:`fem.material`, :mod:`fem.sections`,
:mod:`fem.orientation`, :mod:`fem.elements`, :mod:`fem.entities`,
:mod:`fem.model` (the :class:`Frame` builder), :mod:`fem.assembly`,
:mod:`fem.system`, :mod:`fem.modal`, :mod:`fem.damping`, :mod:`fem.loads`,
:mod:`fem.transient` (with :mod:`fem.modal_integration` and
:mod:`fem.newmark`), :mod:`fem.metrics`, :mod:`fem.serialize`,
:mod:`fem.geometry` and :mod:`fem.reassembly` (the same frame assembled again
at another geometry), :mod:`fem.pulse` (the exact modal response to a
rectangular pulse, its metrics and a mode-truncation bound), :mod:`fem.subspace`
(warm-started subspace iteration with a bound on every eigenvalue's error).

Typical use::

    from cmrobot import fem
    f = fem.Frame()
    a = f.add_node(0.0, 0.0, 0.0)
    b = f.add_node(0.5, 0.0, 0.0)
    f.add_member(a, b, 8, fem.ALUMINIUM_6061_T6, fem.rectangle(0.03, 0.05),
                 ref_vector=(0.0, 0.0, 1.0))
    f.add_mass(b, 2.0, inertia_kgm2=(1e-3, 1e-3, 1e-3))
    f.fix(a)
    system = f.assemble()
    modes = fem.modal_analysis(system)
    damping = fem.RayleighDamping.from_ratios(modes.frequencies_hz[0], 0.02,
                                              modes.frequencies_hz[3], 0.02)
    res = fem.simulate(system, duration_s=2.0, dt_s=1e-4,
                       outputs=[(b, "uy"), (b, "uz")], damping=damping,
                       loads=[fem.NodalLoad(fem.RectangularPulse(-50.0, 0.005), b, "uy")],
                       modal=modes)
    metrics = fem.residual_vibration_metrics(res, modal=modes)
"""

from .damping import RayleighDamping, rayleigh_ratio
from .elements import (
    FORMULATIONS,
    BeamProperties,
    ElementMatrices,
    element_matrices,
    local_mass,
    local_stiffness,
)
from .errors import FEMError, FEMInputError, MechanismError
from .geometry import FrameGeometry
from .loads import (
    HalfSinePulse,
    NodalLoad,
    RectangularPulse,
    SampledHistory,
    StaticRelease,
    VectorLoad,
)
from .material import ALUMINIUM_6061_T6, BEARING_STEEL_52100, Material
from .metrics import (
    MIN_PERIODS_AFTER,
    ResidualVibration,
    Settling,
    residual_vibration,
    residual_vibration_metrics,
    settling_time,
)
from .modal import ModalResult, modal_analysis
from .model import (
    DOF_NAMES,
    AssembledSystem,
    Element,
    Frame,
    Hinge,
    Member,
    NodalMass,
    Node,
)
from .orientation import (
    block_rotation,
    paper_rotation,
    reference_vector_rotation,
    reference_vector_to_roll,
    roll_to_reference_vector,
)
from .pulse import PulseMetrics, PulseResponse, pulse_metrics, pulse_peaks, rectangular_pulse_response
from .reassembly import FrameAssembler
from .sections import Section, circle, hollow_rectangle, rectangle, tube
from .serialize import frame_from_dict, frame_to_dict
from .subspace import extrapolated_guess
from .transient import METHODS, TransientResult, simulate

__all__ = [
    "ALUMINIUM_6061_T6",
    "AssembledSystem",
    "BEARING_STEEL_52100",
    "BeamProperties",
    "DOF_NAMES",
    "Element",
    "ElementMatrices",
    "FEMError",
    "FEMInputError",
    "FORMULATIONS",
    "Frame",
    "FrameAssembler",
    "FrameGeometry",
    "HalfSinePulse",
    "Hinge",
    "METHODS",
    "MIN_PERIODS_AFTER",
    "Material",
    "MechanismError",
    "Member",
    "ModalResult",
    "NodalLoad",
    "NodalMass",
    "Node",
    "PulseMetrics",
    "PulseResponse",
    "RayleighDamping",
    "RectangularPulse",
    "ResidualVibration",
    "SampledHistory",
    "Section",
    "Settling",
    "StaticRelease",
    "TransientResult",
    "VectorLoad",
    "block_rotation",
    "circle",
    "element_matrices",
    "extrapolated_guess",
    "frame_from_dict",
    "frame_to_dict",
    "hollow_rectangle",
    "local_mass",
    "local_stiffness",
    "modal_analysis",
    "paper_rotation",
    "pulse_metrics",
    "pulse_peaks",
    "rayleigh_ratio",
    "rectangle",
    "rectangular_pulse_response",
    "reference_vector_rotation",
    "reference_vector_to_roll",
    "residual_vibration",
    "residual_vibration_metrics",
    "roll_to_reference_vector",
    "settling_time",
    "simulate",
    "tube",
]
