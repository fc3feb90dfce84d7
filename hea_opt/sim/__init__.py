"""The simulated joint: dynamics, regulators, hysteresis, sensors; experiments; calibration.

``Plant(params, config=PlantConfig(), seed=0, external_torque=None)`` steps at a fixed
dt (1 ms); see ``docs/simulator.md`` for the model, the defaults and the sign convention.
"""

from hea_opt.sim.calibration import (
    ElongationFit,
    SpringFit,
    calibrated_params,
    fit_elongation,
    fit_spring,
)
from hea_opt.sim.config import (
    HysteresisConfig,
    JointDynamicsConfig,
    PlantConfig,
    RegulatorConfig,
    SensorConfig,
    SpringConfig,
    load_plant_config,
    plant_config_from_mapping,
    plant_toml,
)
from hea_opt.sim.experiments import (
    PushTestResult,
    SimulationResult,
    StepTestResult,
    push_test,
    simulate,
    step_test,
)
from hea_opt.sim.forcelaw import ForceLaw, PaperForceLaw, PolynomialForceLaw, make_force_law
from hea_opt.sim.plant import Plant, Probe

__all__ = [
    "ElongationFit",
    "PushTestResult",
    "SimulationResult",
    "SpringFit",
    "StepTestResult",
    "calibrated_params",
    "fit_elongation",
    "fit_spring",
    "push_test",
    "simulate",
    "step_test",
    "ForceLaw",
    "HysteresisConfig",
    "JointDynamicsConfig",
    "PaperForceLaw",
    "Plant",
    "PlantConfig",
    "PolynomialForceLaw",
    "Probe",
    "RegulatorConfig",
    "SensorConfig",
    "SpringConfig",
    "load_plant_config",
    "make_force_law",
    "plant_config_from_mapping",
    "plant_toml",
]
