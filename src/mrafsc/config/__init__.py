"""The configuration layer: the only reader of TOML tables.

A scenario file (:func:`load_scenario`) describes one closed-loop run; a sweep file
(:mod:`mrafsc.sweep`) varies a scenario's keys. The keys of each table come from the parameter
objects the table builds, their declared specs (:mod:`mrafsc.specs`, :mod:`mrafsc.config.schema`);
every value is read strictly (:mod:`mrafsc.config.values`) and the cost of a run is bounded
(:mod:`mrafsc.config.limits`).
``docs/config.md``, the reference of every table and key, is generated from the same source
(``python -m mrafsc.config.reference --write docs/config.md``).

Modules: :mod:`~mrafsc.config.scenario` (the file and its tables),
:mod:`~mrafsc.config.plants` (``[plant]`` models, ``[sensor]``),
:mod:`~mrafsc.config.controllers`, :mod:`~mrafsc.config.trajectory`,
:mod:`~mrafsc.config.faults`, :mod:`~mrafsc.config.toml` (reading files).
"""

from .controllers import CONTROLLER_KINDS, baselines_from_config, controller_from_config
from .faults import check_against_plant, fault_from_table, faults_from_config
from .limits import MAX_PLANT_STEPS, MAX_RECORDED_VALUES, MAX_RULE_EVALUATIONS
from .plants import PLANT_MODELS, encoder_from_config, plant_from_config
from .scenario import (
    REQUIRED_SECTIONS,
    SECTIONS,
    Scenario,
    load_scenario,
    merge,
    scenario_from_dict,
    simulation_from_config,
)
from .toml import parse_toml, read_toml
from .trajectory import TRAJECTORY_KINDS, trajectory_from_config
from .values import reject_unknown, short

__all__ = [
    "CONTROLLER_KINDS",
    "MAX_PLANT_STEPS",
    "MAX_RECORDED_VALUES",
    "MAX_RULE_EVALUATIONS",
    "PLANT_MODELS",
    "REQUIRED_SECTIONS",
    "SECTIONS",
    "Scenario",
    "TRAJECTORY_KINDS",
    "baselines_from_config",
    "check_against_plant",
    "controller_from_config",
    "encoder_from_config",
    "fault_from_table",
    "faults_from_config",
    "load_scenario",
    "merge",
    "parse_toml",
    "plant_from_config",
    "read_toml",
    "reject_unknown",
    "scenario_from_dict",
    "short",
    "simulation_from_config",
    "trajectory_from_config",
]
