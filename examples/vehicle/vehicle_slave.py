"""RigidBodyVehicle: the example 6-DoF vehicle (rigidbody.py) as an FMI 2.0 co-simulation FMU.

Build it (next to this file): ``pythonfmu build -f vehicle_slave.py rigidbody.py``.
Parameters (fixed): the start (lat0_deg, lon0_deg, h0, speed, heading_deg), mass and
inertia, damping, agility (manoeuvre scale) and the Integer ``substeps`` (RK4 steps
per communication step). Outputs: exactly GGSensor's inputs, at the current time.
No inputs: the manoeuvre is scripted inside the model.
"""
import math
from xml.etree.ElementTree import SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from rigidbody import OUTPUT_NAMES, RigidBody

_UNIT = {"r": "m", "v": "m/s", "acc": "m/s2", "q": "1", "w": "rad/s", "dw": "rad/s2"}
_BASE = {"m": {"m": "1"}, "m/s": {"m": "1", "s": "-1"}, "m/s2": {"m": "1", "s": "-2"}, "1": {},
         "rad/s": {"rad": "1", "s": "-1"}, "rad/s2": {"rad": "1", "s": "-2"},
         "deg": {"rad": "1", "factor": "0.017453292519943295"}, "kg": {"kg": "1"},
         "kg.m2": {"kg": "1", "m": "2"}, "N.m.s": {"kg": "1", "m": "2", "s": "-1"}}
_WHAT = {"r": "position of O, ECEF", "v": "velocity of O relative to the Earth, ECEF axes",
         "acc": "acceleration of O relative to the Earth, d2r/dt2 in ECEF",
         "q": "attitude quaternion body->ECEF, scalar first", "w": "absolute angular rate, body axes",
         "dw": "absolute angular acceleration, body axes"}
#: name: (default, unit, description)
_PARAMETERS = {
    "lat0_deg": (45.0, "deg", "start latitude, geodetic WGS-84 [deg]"),
    "lon0_deg": (10.0, "deg", "start longitude [deg]"),
    "h0": (3000.0, "m", "start height above the WGS-84 ellipsoid [m]"),
    "speed": (200.0, "m/s", "start speed, level [m/s]"),
    "heading_deg": (30.0, "deg", "start heading from east, counter-clockwise [deg]"),
    "mass": (500.0, "kg", "mass [kg]"),
    "Jx": (400.0, "kg.m2", "moment of inertia about body x [kg m2]"),
    "Jy": (700.0, "kg.m2", "moment of inertia about body y [kg m2]"),
    "Jz": (900.0, "kg.m2", "moment of inertia about body z [kg m2]"),
    "damping": (150.0, "N.m.s", "damping of the rate relative to the Earth [N m s]"),
    "agility": (1.0, "1", "scale of the scripted manoeuvre (0: straight, unforced)"),
}


class RigidBodyVehicle(Fmi2Slave):
    """A 6-DoF rigid body over a rotating J2 Earth, commanded force and torque, RK4."""

    author = "ggins example"
    description = ("6-DoF rigid-body vehicle over a rotating J2 Earth, scripted force and "
                   "torque, fixed-step RK4; outputs the kinematic state GGSensor takes in")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.body = None
        self._initialising = False
        self.substeps = 4
        for name, (default, _, text) in _PARAMETERS.items():
            setattr(self, name, default)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed, description=text))
        self.register_variable(Integer("substeps", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description="RK4 steps per communication step, >= 1"))
        for name in OUTPUT_NAMES:
            setattr(self, name, 0.0)
            group = name.split("_")[0]
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        description=f"{_WHAT[group]}, {name[-1]} [{_UNIT[group]}]"))

    def to_xml(self, model_options=dict()):
        """pythonfmu's description plus units and the InitialUnknowns fmpy validates."""
        root = super().to_xml(model_options)
        units = {name: u for name, (_, u, _) in _PARAMETERS.items()}
        units.update({n: _UNIT[n.split("_")[0]] for n in OUTPUT_NAMES})
        ud = root.makeelement("UnitDefinitions", {})
        for u in dict.fromkeys(units.values()):
            SubElement(SubElement(ud, "Unit", name=u), "BaseUnit", _BASE[u])
        root.insert(list(root).index(root.find("CoSimulation")) + 1, ud)
        for sv in root.find("ModelVariables"):
            if sv.find("Real") is not None:
                sv.find("Real").set("unit", units[sv.get("name")])
        ms = root.find("ModelStructure")
        iu = SubElement(ms, "InitialUnknowns")
        for u in ms.find("Outputs"):
            SubElement(iu, "Unknown", index=u.get("index"))
        return root

    def _publish(self):
        for name, value in zip(OUTPUT_NAMES, self.body.outputs()):
            setattr(self, name, value)

    def enter_initialization_mode(self):
        self._initialising = True

    def get_real(self, vrs):
        """In Initialization Mode too, the outputs are the start state of the parameters
        set so far: FMI 2.0 masters may read calculated outputs there, and libcosim and
        fmpy's container pass them on as the inputs of the first doStep."""
        if self._initialising:
            self._start()
        return super().get_real(vrs)

    def exit_initialization_mode(self):
        self._initialising = False
        self._start()

    def _start(self):
        try:
            if not (isinstance(self.substeps, int) and self.substeps >= 1):
                raise ValueError(f"substeps = {self.substeps!r}: must be an integer >= 1")
            bad = [n for n in _PARAMETERS if not math.isfinite(getattr(self, n))]
            bad += [n for n in ("mass", "Jx", "Jy", "Jz") if not getattr(self, n) > 0]
            if bad:
                raise ValueError(f"parameters not finite or not > 0: {', '.join(bad)}")
            self.body = RigidBody(self.lat0_deg, self.lon0_deg, self.h0, self.speed,
                                  self.heading_deg, self.mass, (self.Jx, self.Jy, self.Jz),
                                  self.damping, self.agility)
            self._publish()
        except Exception as exc:  # an escaping exception is fatal with its message lost
            self.body = None
            self.log(f"RigidBodyVehicle: refused: {type(exc).__name__}: {exc}", Fmi2Status.error)

    def do_step(self, current_time, step_size):
        if self.body is None:
            self.log("RigidBodyVehicle: not initialised (refused)", Fmi2Status.error)
            return False
        try:
            self.body.advance(current_time, step_size, self.substeps)
            self._publish()
            return all(map(math.isfinite, self.body.x))
        except Exception as exc:  # noqa: BLE001
            self.log(f"RigidBodyVehicle: doStep: {type(exc).__name__}: {exc}", Fmi2Status.error)
            return False
