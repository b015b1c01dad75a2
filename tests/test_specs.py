"""The declared parameter specs: one source for validation, the TOML tables, the sweep, the tuner."""

from __future__ import annotations

import dataclasses
import inspect
import re
from pathlib import Path

import pytest

from mrafsc.adaptation import LAWS
from mrafsc.config.hardware import HARDWARE_KINDS
from mrafsc.config.schema import keys_of
from mrafsc.config.tables import all_keys, tables
from mrafsc.controllers.gains import DESIGNS, GainRule
from mrafsc.controllers.mrafsc import FORMS, MRAFSCParams
from mrafsc.errors import InputError, InputTypeError
from mrafsc.faults import DROPOUT_MODES, NAN_VALUES, SPIKE_SIGNS
from mrafsc.plants.actuators import COULOMB_SIGNS, INPUTS
from mrafsc.plants.mujoco import MJCF_INTEGRATORS
from mrafsc.reference import REFERENCE_MODES
from mrafsc.simulation import ENGINES, SimulationConfig
from mrafsc.specs import Spec, declare, param, specs_of, validate
from mrafsc.sweep import PARAMETERS
from mrafsc.trajectories import _SCHEDULE_MODES

SRC = Path(__file__).resolve().parents[1] / "src" / "mrafsc"

#: Every key that takes one of a list of names, and the package's constant that lists them.
CONSTANTS = {
    "simulation.engine": ENGINES,
    "plant.coulomb_sign": COULOMB_SIGNS,
    "plant.input": INPUTS,
    "plant.integrator": MJCF_INTEGRATORS,
    "controller.form": FORMS,
    "controller.law": LAWS,
    "controller.reference_mode": REFERENCE_MODES,
    "controller.design": DESIGNS,
    "trajectory.mode": _SCHEDULE_MODES,
    "faults.spikes.sign": SPIKE_SIGNS,
    "faults.drive_dropout.mode": DROPOUT_MODES,
    "faults.nan_measurement.value": NAN_VALUES,
    "hardware.kind": HARDWARE_KINDS,
}


def test_every_choice_list_equals_its_constant():
    seen = set()
    for section, table in tables():
        for name, key in table.keys.items():
            if key.spec is None or not key.spec.choices:
                continue
            full = f"{section}.{name}"
            assert full in CONSTANTS, f"{full} takes choices that no constant of the test names"
            assert key.type.options == tuple(CONSTANTS[full]), full
            seen.add(full)
    assert seen == set(CONSTANTS)


def test_a_law_of_laws_is_accepted_by_the_object_and_by_toml():
    # the drift the specs remove: TOML's list was once read from a docstring, not from LAWS
    table = next(t for s, t in tables() if s == "controller" and t.owner == "MRAFSCParams")
    for law in LAWS:
        assert MRAFSCParams(law=law).law == law
        assert table.read({"law": law}, n=3)["law"] == law
    with pytest.raises(InputError, match=r"'law' parameter of MRAFSCParams must be one of 'gradient'"):
        MRAFSCParams(law="sign-fix")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"eta": 0.0}, r"'eta' parameter of MRAFSCParams must be > 0 elementwise\. Got \[0\., 0\., 0\.\]"),
        ({"mu": -0.01}, r"'mu' parameter of MRAFSCParams must be >= 0"),
        ({"beta": [10.0, 10.0]}, r"'beta' parameter of MRAFSCParams must have shape \(3,\)\. Got shape \(2,\)"),
        ({"sigma": 1e-4}, r"'sigma' parameter of MRAFSCParams must be >= 0\.001"),
        ({"n_joints": 13}, r"'n_joints' parameter of MRAFSCParams must be <= 12"),
        ({"labels": (-2000.0, 0.0)}, r"'labels' parameter of MRAFSCParams must be >= -1000"),
        ({"form": "mim0"}, r"'form' parameter of MRAFSCParams must be one of 'mimo', 'siso'"),
    ],
)
def test_mrafsc_params_are_checked_by_their_specs(kwargs, match):
    with pytest.raises(InputError, match=match):
        MRAFSCParams(**kwargs)


def test_flags_take_bools_only():
    with pytest.raises(InputTypeError, match=r"'projection' parameter of MRAFSCParams must be a bool"):
        MRAFSCParams(projection=1)
    with pytest.raises(InputTypeError, match=r"'record_theta' parameter of SimulationConfig must be a bool"):
        SimulationConfig(duration=1.0, record_theta="yes")


def test_checked_values_have_the_declared_shapes():
    p = MRAFSCParams(n_joints=2, eta=5.0, labels=[-1, 1])
    assert p.eta.shape == (2,) and not p.eta.flags.writeable
    assert p.labels == (-1.0, 1.0) and isinstance(p.labels, tuple)
    s = SimulationConfig(duration=2.0, seed=3)
    assert (s.substeps, s.seed, type(s.seed)) == (5, 3, int)


def test_the_tables_keys_are_the_objects_declared_specs():
    declared = specs_of(MRAFSCParams)
    table = next(t for s, t in tables() if s == "controller" and t.owner == "MRAFSCParams")
    for name, spec in declared.items():
        if name == "n_joints":
            continue
        key = table.keys[name]
        assert (key.unit, key.doc, key.spec.low, key.spec.low_inclusive) == (
            spec.unit,
            spec.doc,
            spec.low,
            spec.low_inclusive,
        )


def test_every_declared_parameter_is_documented_in_its_docstring():
    """Declare, then check the docstring against the declaration (numpydoc ``name : type`` lines)."""
    objects = {key.owner for _, table in tables() for key in table.keys.values() if key.spec is not None}
    found = {}
    for _, table in tables():
        for key in table.keys.values():
            if key.spec is not None:
                found.setdefault(key.owner, set()).add(key.param)
    assert len(objects) >= 20
    import mrafsc.config.controllers as cc
    import mrafsc.config.hardware as ch
    import mrafsc.controllers as co
    import mrafsc.faults as fa
    import mrafsc.plants as pl
    import mrafsc.plants.mujoco as mj
    import mrafsc.trajectories as tr

    where = {**vars(cc), **vars(co), **vars(ch), **vars(fa), **vars(pl), **vars(mj), **vars(tr)}
    where.update(MRAFSCParams=MRAFSCParams, GainRule=GainRule, SimulationConfig=SimulationConfig)
    for owner, names in found.items():
        head, _, tail = owner.partition(".")
        obj = where[head] if not tail else getattr(where[head], tail)
        doc = inspect.getdoc(obj) or ""
        if "Parameters\n----------" not in doc and inspect.isclass(obj):
            doc += inspect.getdoc(obj.__init__) or ""
        # the loaders document their arm's parameters "as in" the arm class
        doc += inspect.getdoc({"load_mjcf_arm": mj.MJCFArm, "load_urdf_arm": pl.Arm}.get(owner, None)) or ""
        documented = set()
        for line in doc.splitlines():
            m = re.match(r"^\s*([A-Za-z_][\w, ]*?)\s*:", line)
            if m:
                documented.update(n.strip() for n in m.group(1).split(","))
        missing = names - documented
        assert not missing, f"{owner} declares {sorted(missing)} without documenting them"


def test_an_undeclared_parameter_is_refused_by_the_schema():
    @dataclasses.dataclass(frozen=True)
    class Half:
        a: float = param(1.0, "real", "declared")
        b: float = 2.0

    with pytest.raises(TypeError, match=r"'b' of .*Half has no declared spec"):
        keys_of(Half)
    assert set(keys_of(Half, exclude=("b",))) == {"a"}


def test_declare_names_only_real_parameters():
    def f(x: float = 1.0) -> float:
        return x

    with pytest.raises(TypeError, match=r"has no parameter y"):
        declare(y=Spec("real", "no such parameter"))(f)
    g = declare(x=Spec("real", "the x", unit="m", low=0.0))(f)
    assert specs_of(g)["x"].default == 1.0 and specs_of(g)["x"].unit == "m"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kind": "float", "doc": ""}, r"'kind' of a Spec must be one of"),
        ({"kind": "choice", "doc": ""}, r"choices if and only if"),
        ({"kind": "real", "doc": "", "shape": 0}, r"'shape' of a Spec"),
        ({"kind": "real", "doc": "", "low": 0.0, "search": (-1.0, 1.0, False)}, r"'search' range"),
    ],
)
def test_a_bad_spec_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Spec(**kwargs)


def test_validate_checks_a_user_dataclass():
    @dataclasses.dataclass(frozen=True)
    class Gains:
        k: object = param(1.0, "real_or_vector", "gain", shape="n", low=0.0, low_inclusive=False)

        def __post_init__(self) -> None:
            validate(self, n=2)

    assert Gains(3.0).k.tolist() == [3.0, 3.0]
    with pytest.raises(InputError, match=r"'k' parameter of Gains must be > 0"):
        Gains([1.0, 0.0])


def test_the_sweep_parameters_are_the_numeric_keys_of_the_tables():
    keys = all_keys()
    # keys that TOML accepts and that the hand-kept table could not sweep
    for name in ("controller.derivative_filter", "plant.viscous", "controller.eta", "sensor.delay_samples"):
        assert name in PARAMETERS
    for name, info in PARAMETERS.items():
        if name in ("trajectory.omega", "trajectory_speed"):
            continue
        spec = keys[name].spec
        assert spec.numeric
        if spec.low is not None:
            assert (info.low, info.low_inclusive) == (spec.low, spec.low_inclusive)
        assert info.integer == (spec.kind == "int")
    with pytest.raises(ValueError, match=r"'controller\.eta'.*must be in \(0, "):
        PARAMETERS["controller.eta"].check(0.0)


def test_no_docstring_is_parsed_for_the_schema():
    for path in (SRC / "config").glob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"^import re$|\bre\.|regex", text, re.MULTILINE), path.name
