"""``--prior`` of benchmark, identify and validate: models that learn the residual from a prior.

``benchmark --prior DESIGN`` wraps every model of the zoo in
:class:`~continuumlab.models.residual.PriorResidual` (the prior robot's inverse
solve, :class:`~continuumlab.collection.prior.PriorInverse`, plus the model of
what the measurements add to it), ranks the prior's own inverse beside them as
``prior:<name>``, saves the residual models in ``OUT/models`` and the prior in
``OUT/prior.json``. ``identify`` and ``validate`` read that file back and add the
prior again, so that a residual model is never used as the whole map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from continuumlab.cli.app import fail

PRIOR_HELP = (
    "Physics prior: a design preset or design JSON. Every model learns the residual from "
    "the prior robot's inverse solve; the prior alone is ranked as 'prior:<name>'."
)


def prior_zoo(zoo: dict[str, Any], spec: str, workers: int = 1) -> tuple[dict[str, Any], Any]:
    """The zoo with every model learning the residual from ``spec``'s inverse, and the prior."""
    from continuumlab.collection.prior import load_prior, residual_zoo
    from continuumlab.errors import ContinuumLabError

    try:
        prior = load_prior(spec, workers=workers)
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
    wrapped, skipped = residual_zoo(zoo, prior)
    for name in skipped:
        typer.echo(f"--prior: {name} reads a history of inputs, which has no prior; left out")
    return wrapped, prior


def residual_models(board: Any, prior: Any) -> None:
    """Keep the residual models as the board's fitted ones (the prior goes to prior.json)."""
    from continuumlab.collection.prior import keep_residuals

    keep_residuals(board, prior)


def with_recorded_prior(models: Path, fitted: dict[str, Any], spec: str) -> dict[str, Any]:
    """Loaded models with the prior added back, when the benchmark recorded one (or ``spec``).

    A folder of residual models (``prior.json`` beside ``models/``) needs its prior;
    ``spec`` must then name the same robot. Without a record, ``spec`` wraps the
    loaded models as residuals of it, and the prior alone joins them.
    """
    from continuumlab.collection.prior import add_prior, load_prior, recorded_prior
    from continuumlab.errors import ContinuumLabError

    try:
        prior = recorded_prior(models.parent)
        if prior is not None and spec and load_prior(spec).design != prior.design:
            raise fail(
                f"--prior {spec}: the models in {models} are residuals of another prior "
                f"({prior.name}, {models.parent / 'prior.json'}); leave --prior out to use it"
            )
        if prior is None and spec:
            prior = load_prior(spec)
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
    return fitted if prior is None else add_prior(fitted, prior)
