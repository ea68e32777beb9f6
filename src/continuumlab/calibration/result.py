"""``calibration.json``: what a calibration fitted, how sure it is, and how well it predicts.

One :class:`CalibrationResult` per calibration, versioned and strict as every
saved result (:mod:`continuumlab.results`). Residuals are RMS of simulated minus
measured pose, per pose column, in that column's own unit, on the fitted rows and
on the held-out targets, for the start design ("before") and the calibrated one
("after").
"""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict

from continuumlab.results import SavedResult

_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


class ParameterEstimate(BaseModel):
    """One fitted design parameter.

    Attributes
    ----------
    name : str
        Path into the design (``"bending_stiffness_Nm2"``, ``"tendons.2.slack_mm"``).
    unit : str
    scale : str
        ``"log"`` or ``"linear"``: how the fit moved it.
    start, estimate, lower, upper : float
        Start value, calibrated value and the fit's bounds, in ``unit``.
    standard_error : float or None
        From the Jacobian at the solution, (JᵀJ)⁻¹·s², in ``unit``; None for a
        parameter that is not identifiable (held at its start value).
    identifiable : bool
        False when its effect on the measured poses cannot be told apart from the
        others' (see :attr:`CalibrationResult.identifiability_rule`).
    at_bound : bool
        The estimate sits on a bound: the data push it further; its standard
        error describes the constrained fit only.
    note : str
        Why it is not identifiable, in words ('' when it is).
    """

    model_config = _STRICT

    name: str
    unit: str
    scale: str
    start: float
    estimate: float
    lower: float
    upper: float
    standard_error: float | None
    identifiable: bool
    at_bound: bool
    note: str


class OutputResidual(BaseModel):
    """RMS of simulated minus measured, for one pose column, in its unit.

    ``heldout_*`` are None when no targets were held out; ``noise_sd`` is the noise
    floor (standard deviation over repeats, propagated from the commands' scatter
    too) that weights this column, None without repeats.
    """

    model_config = _STRICT

    column: str
    unit: str
    noise_sd: float | None
    fit_before: float
    fit_after: float
    heldout_before: float | None
    heldout_after: float | None


class CalibrationResult(SavedResult):
    """``calibration.json`` of ``continuumlab calibrate``.

    Attributes
    ----------
    parameters : list of ParameterEstimate
    residuals : list of OutputResidual
    fit_rows, heldout_rows, heldout_targets : int
    holdout_fraction : float
        Share of the targets held out (split by target as the benchmark splits).
    seed : int
        Seed of the split and of the multistart points.
    weighting : str
        How residuals were weighted, in words.
    replayed_in_order : bool
        Whether the rows were simulated along their recorded paths.
    identifiability_rule : str
        The rule that flags a parameter, in words.
    starts : int
        Multistart points tried (besides the start design).
    evaluations : int
        Residual evaluations of the simulator over the fitted rows (Jacobian columns
        included).
    simulator_calls : int
        Single-pose settles, all told.
    cost_before, cost_after : float
        Half the sum of squared weighted residuals on the fitted rows.
    converged_share : float
        Share of the fitted rows that settle on the calibrated design.
    """

    VERSION: ClassVar[int] = 1
    FILE: ClassVar[str] = "calibration.json"
    WHAT: ClassVar[str] = "calibration file"

    parameters: list[ParameterEstimate]
    residuals: list[OutputResidual]
    fit_rows: int
    heldout_rows: int
    heldout_targets: int
    holdout_fraction: float
    seed: int
    weighting: str
    replayed_in_order: bool
    identifiability_rule: str
    starts: int
    evaluations: int
    simulator_calls: int
    cost_before: float
    cost_after: float
    converged_share: float

    def not_identifiable(self) -> list[str]:
        """Names of the parameters held at their start (not identifiable)."""
        return [p.name for p in self.parameters if not p.identifiable]

    def summary_line(self) -> str:
        """One line for the console: the held-out (else fitted) RMS before -> after, and the
        parameters that could not be identified."""
        held = self.heldout_rows > 0
        parts = []
        for r in self.residuals:
            before = r.heldout_before if held else r.fit_before
            after = r.heldout_after if held else r.fit_after
            parts.append(f"{r.column} {before:.3g} -> {after:.3g} {r.unit}".rstrip())
        where = "held-out" if held else "fitted"
        line = f"calibrated {len(self.parameters)} parameters; {where} RMS " + ", ".join(parts)
        flagged = self.not_identifiable()
        if flagged:
            line += f"; not identifiable (held at start): {', '.join(flagged)}"
        return line
