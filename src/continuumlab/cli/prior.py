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
    from continuumlab.collection.prior import load_prior
    from continuumlab.errors import ContinuumLabError
    from continuumlab.models.residual import PriorResidual

    try:
        prior = load_prior(spec, workers=workers)
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
    wrapped: dict[str, Any] = {}
    for name, model in zoo.items():
        if "window" in model.get_params():  # reads a history of inputs: no prior at those
            typer.echo(f"--prior: {name} reads a history of inputs; benchmarked without the prior")
            continue
        wrapped[name] = PriorResidual(model, prior)
    wrapped[f"prior:{prior.name}"] = PriorResidual(None, prior)
    return wrapped, prior


def residual_models(board: Any, prior: Any) -> None:
    """Keep the residual models as the board's fitted ones (the prior goes to prior.json)."""
    from continuumlab.models.residual import PriorResidual

    kept = {}
    for name, model in board.fitted.items():
        if isinstance(model, PriorResidual):
            if model.estimator_ is not None:
                kept[name] = model.estimator_
        else:
            kept[name] = model
    board.fitted = kept
    board.info["prior"] = prior.to_dict()
    board.notes.append(
        f"physics prior {prior.name}: every model learned the residual from its inverse solve "
        f"({prior.n_solved} targets solved); models/ holds the residuals, prior.json the prior"
    )


def with_recorded_prior(models: Path, fitted: dict[str, Any], spec: str) -> dict[str, Any]:
    """Loaded models with the prior added back, when the benchmark recorded one (or ``spec``).

    A folder of residual models (``prior.json`` beside ``models/``) needs its prior;
    ``spec`` must then name the same robot. Without a record, ``spec`` wraps the
    loaded models as residuals of it, and the prior alone joins them.
    """
    from continuumlab.collection.prior import PriorRecord, load_prior
    from continuumlab.errors import ContinuumLabError
    from continuumlab.models.residual import PriorResidual

    record_file = models.parent / PriorRecord.FILE
    try:
        prior = None
        if record_file.is_file():
            prior = PriorRecord.load(record_file).inverse()
            if spec and load_prior(spec).design != prior.design:
                raise fail(
                    f"--prior {spec}: the models in {models} are residuals of another prior "
                    f"({prior.name}, {record_file}); leave --prior out to use it"
                )
        elif spec:
            prior = load_prior(spec)
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
    if prior is None:
        return fitted
    out: dict[str, Any] = {n: PriorResidual.prefit(m, prior) for n, m in fitted.items()}
    out[f"prior:{prior.name}"] = PriorResidual.prefit(None, prior)
    return out
