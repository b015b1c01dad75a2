"""Bounded cost: what a scenario asks for is counted when it is loaded, and refused above limits.

A run costs control steps (``duration * control_rate``), plant steps (control steps times RK4
``substeps``), rule evaluations (control steps times the rules of the MRAFSC's rule base times
the joints) and memory for what it records. Each is computed from the scenario's tables
before anything runs, and a scenario above a limit is refused with a message saying how to ask
for less. The limits are generous for the paper's experiments (12 s at 200 Hz is 12,000 plant
steps) and for hour-long runs (3,600 s at 200 Hz with 5 substeps is 3.6e6 plant steps).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "MAX_PLANT_STEPS",
    "MAX_RECORDED_VALUES",
    "MAX_RULE_EVALUATIONS",
    "check_run_size",
    "check_plant_steps",
    "check_rules",
    "check_delay",
    "recorded_values",
]

#: Plant (RK4) steps of one run.
MAX_PLANT_STEPS = 10**8
#: Numbers recorded by one run (8 bytes each: 1e7 values are 76 MiB).
MAX_RECORDED_VALUES = 10**7
#: Rule evaluations of one run: control steps x rules x joints.
MAX_RULE_EVALUATIONS = 10**10

#: Per recorded sample the simulator keeps 9 arrays of n values (q, qd, q_meas, q_d, q_m, e, s,
#: volts, torque) and 3 scalars (t, ``|theta|``, max ``|theta|``).
_ARRAYS, _SCALARS = 9, 3


def recorded_values(sim: Any, n: int, theta_size: int = 0) -> int:
    """Numbers recorded by a run of ``n`` joints; ``theta_size`` = rules x joints if theta(t) is recorded."""
    samples = -(-sim.n_steps // sim.record_every)
    count: int = samples * (_ARRAYS * n + _SCALARS + (theta_size if sim.record_theta else 0))
    return count


def check_run_size(sim: Any, n: int | None) -> None:
    """Refuse a run of more than :data:`MAX_PLANT_STEPS` plant steps or
    :data:`MAX_RECORDED_VALUES` recorded values (``n`` joints; None: not yet known)."""
    steps = sim.n_steps
    plant_steps = steps * sim.substeps
    too_many = plant_steps > MAX_PLANT_STEPS
    values = recorded_values(sim, n) if n is not None else 0
    too_big = values > MAX_RECORDED_VALUES
    if not (too_many or too_big):
        return
    parts = [
        f"{steps} control steps (duration = {sim.duration:g} s at control_rate = {sim.control_rate:g} Hz) "
        f"x {sim.substeps} substeps = {plant_steps:.3g} plant steps"
        + (f" (at most {MAX_PLANT_STEPS:.0e})" if too_many else "")
    ]
    if n is not None:
        gib = values * 8 / 2**30
        parts.append(
            f"recording {values:.3g} values ({gib:.3g} GiB"
            + (f"; at most {MAX_RECORDED_VALUES:.0e} values)" if too_big else ")")
        )
    hint = "a shorter duration, a lower control_rate or fewer substeps" if too_many else ""
    if too_big:
        hint = (hint + ", or " if hint else "") + "a larger record_every (record every k-th step)"
    raise ValueError(f"[simulation] The run is too large: {'; '.join(parts)}. Ask for less: {hint}.")


def check_plant_steps(sim: Any, plant: Any) -> None:
    """Refuse a plant that steps itself (an MJCF arm) whose own steps over the run exceed
    :data:`MAX_PLANT_STEPS`, or whose ``timestep`` the user set does not divide the control period.

    Such a plant is advanced once per control period and splits the period into its own steps
    (``plant.steps_per_period(period) -> (k, h)``): a run costs ``n_steps * k`` of them, whatever
    ``[simulation] substeps`` says (a file's ``timestep`` of 1e-9 s would take 5e6 steps per period).
    """
    steps_of = getattr(plant, "steps_per_period", None)
    if steps_of is None:
        return
    try:
        k, h = steps_of(sim.dt)
    except ValueError as exc:
        raise ValueError(f"[plant] {exc}") from None
    total = sim.n_steps * k
    if total > MAX_PLANT_STEPS:
        raise ValueError(
            f"[plant] The run is too large: {sim.n_steps} control steps x {k} MuJoCo steps of {h:.3g} s "
            f"(the plant's timestep) = {total:.3g} plant steps (at most {MAX_PLANT_STEPS:.0e}). Ask for less: a "
            "longer [plant] timestep (or the file's <option timestep>), or a shorter duration."
        )


def check_rules(sim: Any, params: Any) -> None:
    """Refuse an MRAFSC whose rule evaluations over the run exceed :data:`MAX_RULE_EVALUATIONS`,
    or whose recorded theta(t) exceeds :data:`MAX_RECORDED_VALUES`."""
    n = int(params.n_joints)
    labels = len(params.labels)
    rules = labels**n if params.form == "mimo" else labels
    work = sim.n_steps * rules * n
    if work > MAX_RULE_EVALUATIONS:
        raise ValueError(
            f"[controller] The rule base is too large for the run: {rules} rules x {n} joints x "
            f"{sim.n_steps} control steps = {work:.3g} rule evaluations (at most {MAX_RULE_EVALUATIONS:.0e}). "
            "Ask for less: fewer labels, form = 'siso', or a shorter [simulation] duration."
        )
    values = recorded_values(sim, n, rules * n)
    if values > MAX_RECORDED_VALUES:
        raise ValueError(
            f"[simulation] The run is too large: recording theta(t) ({rules} rules x {n} joints per sample) "
            f"makes {values:.3g} values ({values * 8 / 2**30:.3g} GiB; at most {MAX_RECORDED_VALUES:.0e}). "
            "Ask for less: record_theta = false, a larger record_every or a shorter duration."
        )


def check_delay(sim: Any, encoder: Any) -> None:
    """Refuse an encoder delay longer than the run (the controller would see only the first sample)."""
    if encoder is None:
        return
    d = int(encoder.delay_samples)
    if d > sim.n_steps:
        raise ValueError(
            f"[sensor] The 'delay_samples' parameter of Encoder must be <= the run's {sim.n_steps} control "
            f"steps (a longer delay shows the controller only the first sample). Got {d} instead."
        )
