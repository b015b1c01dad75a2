"""docs/config.md is generated from the table schemas and kept current."""

from pathlib import Path

from mrafsc.config import reference
from mrafsc.config.controllers import CONTROLLER_KINDS, controller_table
from mrafsc.config.faults import FAULT_KINDS, fault_table
from mrafsc.config.plants import PLANT_MODELS, sensor_table
from mrafsc.config.scenario import simulation_table
from mrafsc.config.trajectory import TRAJECTORY_KINDS, trajectory_table

DOC = Path(__file__).resolve().parents[2] / "docs" / "config.md"


def _tables():
    yield simulation_table()
    yield sensor_table()
    for entry in PLANT_MODELS.values():
        yield entry.table(None)
    for kind in CONTROLLER_KINDS:
        yield controller_table(kind)
    for kind in TRAJECTORY_KINDS:
        yield trajectory_table(kind)
    for kind in FAULT_KINDS:
        yield fault_table(kind)


def test_the_committed_reference_is_current():
    assert DOC.read_text(encoding="utf-8") == reference.render(), (
        "docs/config.md is stale: python -m mrafsc.config.reference --write docs/config.md"
    )


def test_check_mode_reports_a_stale_file(tmp_path, capsys):
    stale = tmp_path / "config.md"
    stale.write_text(reference.render().replace("| `duration` |", "| `durationx` |"))
    assert reference.main(["--check", str(stale)]) == 1
    assert "stale" in capsys.readouterr().err
    assert reference.main(["--write", str(stale)]) == 0
    assert reference.main(["--check", str(stale)]) == 0


def test_every_key_is_documented_with_a_type_and_a_description():
    text = reference.render()
    for table in _tables():
        for key in table.keys.values():
            assert key.doc, f"[{table.name}] {key.name} has no description"
            assert f"| `{key.name}` |" in text


def test_the_urdf_table_takes_every_load_urdf_arm_and_drive_option():
    """Keys come from the objects: nothing load_urdf_arm accepts is missing from [plant]."""
    import inspect

    from mrafsc.plants import load_urdf_arm
    from mrafsc.plants.arm import DRIVE_FIELDS

    keys = set(PLANT_MODELS["urdf"].table(None).keys)
    params = set(inspect.signature(load_urdf_arm).parameters) - {"drives", "payload", "drive_fields"}
    assert params | set(DRIVE_FIELDS) <= keys
    assert {"backlash", "coulomb_sign", "gravity"} <= keys
